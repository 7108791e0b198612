"""The documentation site and the commands' HTML reports, opened in a real browser.

The site is built with ``mkdocs build --strict`` and served on localhost; headless Chromium
(through playwright, the system's ``/usr/bin/chromium``: nothing is downloaded) opens every page
of the navigation and the ``report.html`` of ``benchmark``, ``sweep`` and ``paper``. Each page
must load, draw every image (``naturalWidth > 0``) and log no console error; a screenshot of each
is saved under the test's temporary folder and its path printed.

Without Chromium (or the docs extra) the tests are skipped, except in CI (``CI`` set), where
that is a failure.
"""

from __future__ import annotations

import functools
import http.server
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("site")]

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path(os.environ.get("SEMIACTIVE_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]  # fmt: skip


# main()'s return value is the exit status (``python -m semiactive.cli`` discards it)
CLI = "import sys; from semiactive.cli.main import main; sys.exit(main())"


def _unavailable(reason: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (required in CI)")
    pytest.skip(reason)


def _semiactive(*args: str, cwd: Path) -> None:
    proc = subprocess.run([sys.executable, "-c", CLI, *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]


def nav_pages() -> list[str]:
    """The site's URL paths of every page of ``mkdocs.yml``'s navigation."""
    import yaml

    def walk(item):
        if isinstance(item, str):
            yield item
        elif isinstance(item, list):
            for x in item:
                yield from walk(x)
        elif isinstance(item, dict):
            for x in item.values():
                yield from walk(x)

    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]
    paths = []
    for md in walk(nav):
        stem = md.removesuffix(".md")
        paths.append("" if stem == "index" else stem.removesuffix("/index") + "/")
    return paths


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        _unavailable(f"no Chromium at {CHROMIUM} (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("playwright is not installed (pip install '.[docs]')")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


def check_page(browser, url: str, shot: Path) -> None:
    """Open ``url``: it loads, every image is drawn, no console error; save a screenshot."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        response = page.goto(url, wait_until="load")
        assert response is not None and response.ok, f"{url}: {response and response.status}"
        page.wait_for_load_state("networkidle")
        images = page.evaluate(
            "Array.from(document.images).map(i => [i.currentSrc || i.src, i.complete,"
            " i.naturalWidth])"
        )
        broken = [src[:120] for src, complete, width in images if not (complete and width > 0)]
        assert not broken, f"{url}: images not drawn: {broken}"
        assert not errors, f"{url}: console errors: {errors}"
        # the viewport only: a long API page is taller than what Chromium captures
        page.screenshot(path=str(shot))
        print(f"screenshot: {shot}")
    finally:
        page.close()


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    try:
        import mkdocs  # noqa: F401
    except ImportError:
        _unavailable("mkdocs is not installed (pip install '.[docs]')")
    out = tmp_path_factory.mktemp("site") / "site"
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d",
                           str(out)], cwd=ROOT, capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):  # no line per request on stderr
            pass

    handler = functools.partial(Quiet, directory=str(out))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()


def test_every_page_of_the_site_loads_with_its_images(site, browser, tmp_path):
    pages = nav_pages()
    assert len(pages) >= 20 and "api/cli/" in pages and "timings/" in pages
    for i, path in enumerate(pages):
        name = path.strip("/").replace("/", "-") or "index"
        check_page(browser, site + path, tmp_path / f"page{i:02d}-{name}.png")


def test_the_site_shows_the_figures_and_the_generated_reference(site, browser):
    """The pages are not empty shells: the gallery draws the figures of docs/img, the API
    pages hold the docstrings, the CLI page every command."""
    page = browser.new_page()
    try:
        page.goto(site + "gallery/")
        drawn = page.evaluate("Array.from(document.images).filter(i => i.naturalWidth > 0)"
                              ".map(i => i.src.split('/').pop())")  # fmt: skip
        assert sorted(set(drawn)) == sorted(p.name for p in (ROOT / "docs" / "img").glob("*.png"))
        page.goto(site + "api/sim/")
        assert "SimulationResult" in page.inner_text("article")
        page.goto(site + "api/cli/")
        text = page.inner_text("article")
        for command in ("benchmark", "identify", "paper", "simulate", "sweep"):
            assert f"semiactive {command}" in text, command
    finally:
        page.close()


def test_the_benchmark_report(browser, tmp_path):
    _semiactive("benchmark", "--controllers", "passive,skyhook", "--roads", "iso-C",
                "--seeds", "1", "--duration", "0.5", "--freqs", "2", "--out", "bench",
                cwd=tmp_path)  # fmt: skip
    check_page(browser, (tmp_path / "bench" / "report.html").as_uri(), tmp_path / "bench.png")


def test_the_sweep_report(browser, tmp_path):
    (tmp_path / "study.toml").write_text(
        '[sweep]\ncontrollers = ["passive", "skyhook-onoff"]\nroad = "iso-C"\nduration = 0.5\n'
        "runs = 4\nchunk = 2\n[vary]\nm2 = { uniform = [250.0, 450.0] }\n"
    )
    _semiactive("sweep", "study.toml", "--out", "study", "--scheduler", "inline", cwd=tmp_path)
    check_page(browser, (tmp_path / "study" / "report.html").as_uri(), tmp_path / "sweep.png")


def test_the_paper_report(browser, tmp_path):
    # two controllers give every figure of the report (the tutorials' test runs all of them)
    _semiactive("paper", "--controllers", "passive,adaptive", "--out", "paper", cwd=tmp_path)
    check_page(browser, (tmp_path / "paper" / "report.html").as_uri(), tmp_path / "paper.png")
