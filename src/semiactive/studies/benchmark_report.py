"""Outputs of the benchmark: the ranking tables (markdown), the comfort-versus-road-holding
plane, the frequency responses as small multiples, and an offline HTML report."""

from __future__ import annotations

import html
import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from semiactive.ident.rigdata import DEFAULT_RESISTANCE
from semiactive.io.html import figures, markdown_html, page, table
from semiactive.io.plotting import figure_png
from semiactive.studies.benchmark import BOUND, BenchmarkResults, index_units
from semiactive.studies.frequency import ROAD_VELOCITY
from semiactive.studies.step_error import STEP_MARK

__all__ = [
    "FREQUENCY_LABELS",
    "LAW_COLOURS",
    "LAW_MARKERS",
    "benchmark_captions",
    "benchmark_figure_objects",
    "benchmark_figures",
    "benchmark_html",
    "config_table_html",
    "law_styles",
    "ranking_markdown",
]

COLUMNS = (("a_w", "a_w [m/s^2]", 3), ("vdv", "VDV [m/s^1.75]", 3), ("J4", "rms x2'' [m/s^2]", 3),
           ("tyre_load", "tyre load / static", 3), ("susp_rms", "susp. rms [mm]", 2),
           ("susp_peak", "susp. peak [mm]", 2), ("power", "power [W]", 2))  # fmt: skip
VEHICLE_COLUMNS = (("pitch_a_w", "pitch a_w [m/s^2]", 3), ("roll_a_w", "roll a_w [m/s^2]", 3),
                   ("a_v", "a_v [m/s^2]", 3))  # fmt: skip
"""The half and full car's further columns: the weighted pitch and roll (with their axis
factors) and the point vibration total value."""
_MM = {"susp_rms", "susp_peak"}
PREVIEW = "wheelbase-preview"
"""The law whose share of the gap to the bound the ranking reports (on a half or full car)."""


def columns(results: BenchmarkResults) -> tuple[tuple[str, str, int], ...]:
    """The ranking's columns for the benchmark's car: on a half or full car ``a_w`` and VDV
    are the driver's seat's, the tyre load and the strokes the worst corner's."""
    if results.config.car.name == "quarter":
        return COLUMNS
    units = index_units(results.config.car)
    seat = (("a_w", "seat a_w [m/s^2]", 3), ("vdv", "seat VDV [m/s^1.75]", 3),
            ("J4", "rms heave'' [m/s^2]", 3))  # fmt: skip
    worst = (("tyre_load", "worst tyre load / static", 3),
             ("susp_rms", "worst stroke rms [mm]", 2), ("susp_peak", "worst stroke peak [mm]", 2),
             ("power", "power [W]", 2))  # fmt: skip
    return (*seat, *(c for c in VEHICLE_COLUMNS if c[0] in units), *worst)


STYLE = """td:nth-child(2), th:nth-child(2) { text-align: left; }
table.config td, table.config th { text-align: left; }"""
"""The page's own style rules (the ranking's controller column, the configuration table)."""


def _cell(c: dict, key: str, digits: int) -> str:
    scale = 1e3 if key in _MM else 1.0
    if c is None or math.isnan(c["mean"]):
        return "failed"
    txt = f"{scale * c['mean']:.{digits}f}"
    txt += f" ± {scale * c['std']:.{digits}f}" if c["n"] > 1 else ""
    return txt + (f" {STEP_MARK}" if c.get("step_flag") else "")


def road_names(results: BenchmarkResults) -> list[str]:
    """The reported roads, in the order of the configuration."""
    seen: list[str] = []
    for by_road in results.runs.values():
        for r in by_road:
            if r not in seen:
                seen.append(r)
    order = {n: i for i, n in enumerate(results.config.roads)}
    return sorted(seen, key=lambda r: order.get(r.split("-")[0] if r.startswith("paper")
                                                else r, 99))  # fmt: skip


def ranking_markdown(results: BenchmarkResults) -> str:
    """One ranking table per road (by mean ``a_w``, with the distance to the bound where it is
    computed), the bound's checks and the frequency-domain band indices."""
    summ = results.summary()
    cfg = results.config
    out = []
    for road in road_names(results):
        index = cfg.comfort
        ranked = results.ranking(road)
        bound = summ.get(BOUND, {}).get(road, {}).get(index)
        n = max((summ[c][road][index]["n"] for c, _, _ in ranked), default=0)
        head = f"### {road}" + (f" ({n} seeds, mean ± std)" if n > 1 else "")
        out.append(head + "\n")
        shown = columns(results)
        cols = [t for _, t, _ in shown]
        # "above the bound": the mean over the seeds of a_w / the bound's a_w - 1 (a_v on a
        # half or full car)
        with_bound = bound is not None and not math.isnan(bound["mean"])
        if with_bound:
            cols.insert(1, f"{index} above the bound")
        out.append("| rank | controller | " + " | ".join(cols) + " |")
        out.append("|---" * (len(cols) + 2) + "|")
        for i, (ctrl, _, _) in enumerate(ranked, 1):
            cells = [_cell(summ[ctrl][road].get(k), k, d) for k, _, d in shown]
            if with_bound:
                above = results.above_bound(ctrl, road)  # per seed, on common seeds
                gap = "the bound" if ctrl == BOUND else (
                    "failed" if math.isnan(above) else f"{100 * above:+.1f} %")  # fmt: skip
                cells.insert(1, gap)
            out.append(f"| {i} | {ctrl} | " + " | ".join(cells) + " |")
        if with_bound and PREVIEW in summ and road in summ[PREVIEW]:
            best, gaps = results.gap_closed(PREVIEW, road)
            if gaps:
                each = ", ".join(f"seed {k}: " + ("undefined (no gap)" if math.isnan(g) else
                                                  f"{100 * g:+.1f} %")
                                 for k, g in gaps.items())  # fmt: skip
                defined = [g for g in gaps.values() if not math.isnan(g)]
                mean = (f"{100 * float(np.mean(defined)):+.1f} %" if defined
                        else "an undefined share")  # fmt: skip
                out.append(f"\n{PREVIEW} closes {mean} of the gap between the best other "
                           f"causal law ({best}) and the bound ({index}, per seed: "
                           f"{each}).")  # fmt: skip
        out.append("")
    if results.bound:
        out.append("### The bound's checks (optimal-preview)\n")
        out.append("| road | seed | cost, optimiser [m/s^2] | cost, replayed in the engine | "
                   "replay error | best causal | its cost | bound below every causal | "
                   "starts (kept) | IPOPT [s] |")  # fmt: skip
        out.append("|---" * 10 + "|")
        failed_starts = []
        for (road, seed), b in sorted(results.bound.items()):
            log = b.get("window_log", [])
            kept = ", ".join(w["best"] for w in log)
            starts = f"{', '.join(b.get('starts', []))} ({kept})" if log else "–"
            failed_starts += [f"{road} seed {seed}, window from {w['t0']:g} s, start {name}: "
                              f"{w['status'][name]}" for w in log
                              for name, f in w["objective"].items() if f is None]  # fmt: skip
            out.append(f"| {road} | {seed} | {b['cost_model']:.4f} | {b['cost_replayed']:.4f} | "
                       f"{100 * b['replay_error']:+.3f} % | {b['best_causal']} | "
                       f"{b['best_causal_cost']:.4f} | {'yes' if b['below_every_causal'] else 'NO'}"
                       f" | {starts} | {b['seconds']:.0f} |")  # fmt: skip
        if failed_starts:
            out.append("\nStarts IPOPT did not solve (not used): " + "; ".join(failed_starts))
        missing = [r for r in road_names(results) if r not in (cfg.bound_roads or ())]
        if missing:
            out.append(f"\nThe bound is not computed on {', '.join(missing)} (its solves take "
                       "20-40 s per 2 s of road; add roads with --bound-roads).")  # fmt: skip
        out.append("")
    if results.step is not None:
        out += [step_markdown(results.step), ""]
    if results.band:
        out.append("### Frequency domain (0.5-25 Hz, over passive; below 1 = better)\n")
        seat = cfg.car.name != "quarter"
        what, worst = ("seat", "worst ") if seat else ("body", "")
        out.append(f"| controller | comfort (Wk-weighted {what} acceleration) | road holding "
                   f"({worst}tyre load) |")  # fmt: skip
        out.append("|---|---|---|")
        for ctrl, b in sorted(results.band.items(), key=lambda kv: kv[1]["comfort"]):
            out.append(f"| {ctrl} | {b['comfort']:.3f} | {b['road_holding']:.3f} |")
        out.append("")
    return "\n".join(out)


def step_markdown(step) -> str:
    """The step check as a section: what was repeated, the verdict, and per controller its
    largest change (flagged with :data:`~semiactive.studies.step_error.STEP_MARK`)."""
    worst = step.worst()
    lines = ["### Step check", "",
             f"{len(step.runs)} runs repeated at dt / 2 = {step.dt / 2:g} s with the same control "
             f"period {step.control_dt:g} s. " + step.sentence(), "",
             "| controller | largest change | of |", "|---|---|---|"]  # fmt: skip
    for ctrl, by in worst.items():
        if by:
            k = max(by, key=lambda i: by[i])
            over = f" {STEP_MARK}" if by[k] > step.tolerance else ""
            lines.append(f"| {ctrl} | {100 * by[k]:.3g} %{over} | {k} |")
    lines += step.failure_lines()
    return "\n".join(lines)


LAW_COLOURS = (*(f"C{i}" for i in range(10)), "#aec7e8", "#ffbb78", "#98df8a", "#ff9896",
               "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5", "#c7c7c7")  # fmt: skip
"""The colours of the laws on the plane: tab10, then tab20's light shades (20 distinct)."""
LAW_MARKERS = ("o", "s", "D", "^", "v", "<", ">", "p", "h", "P", "X", "d", "H", "8")
"""The markers of the laws on the plane (filled; the star is the bound's)."""
_MS = 6.0  # [pt] a law's marker
_BOUND_MS = 14.0  # [pt] the bound's star
_CURVE_MS = 5.0  # [pt] a point of the constant-voltage curve


def law_styles(names) -> dict[str, tuple[str, str]]:
    """``{law: (colour, marker)}``: a distinct colour for each of the first 20 laws and a
    distinct colour-marker pair for each of the first 140 (the colours cycle with period 20,
    the markers with period 14; their least common multiple is 140)."""
    return {n: (LAW_COLOURS[i % len(LAW_COLOURS)], LAW_MARKERS[i % len(LAW_MARKERS)])
            for i, n in enumerate(names)}  # fmt: skip


def _draw_points(ax, marks: list[dict], curve) -> None:
    """The laws' markers ``marks`` (``x``, ``y`` and plot keywords) and the constant-voltage
    ``curve`` (``(x, y)`` lists or None) on ``ax``."""
    if curve is not None:
        ax.plot(*curve, "-", color="0.55", lw=1.2, marker=".", ms=_CURVE_MS, zorder=1)
    for m in marks:
        ax.plot(m["x"], m["y"], m["marker"], color=m["color"], ms=m["ms"], mec="k", mew=0.5,
                zorder=m["zorder"])  # fmt: skip


def _in_view(ax, p) -> bool:
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    return x0 <= p[0] <= x1 and y0 <= p[1] <= y1


def _pixels(ax, points) -> np.ndarray:
    """``(x, y, radius)`` in display pixels of ``points`` ``(x, y, marker size [pt])``, for
    those inside the view of ``ax`` (the radius: half the marker, its edge and 1 px)."""
    inside = [p for p in points if _in_view(ax, p)]
    if not inside:
        return np.zeros((0, 3))
    xy = ax.transData.transform([(p[0], p[1]) for p in inside])
    radius = [0.5 * p[2] * ax.figure.dpi / 72.0 + 1.0 for p in inside]
    return np.column_stack([xy, radius])


OVERLAP = 0.6
"""Two markers overlap (one hides much of the other) when their centres are closer than this
fraction of the sum of their radii."""


def _overlap(px: np.ndarray, a: int, b: int) -> bool:
    return bool(np.hypot(*(px[a, :2] - px[b, :2])) < OVERLAP * (px[a, 2] + px[b, 2]))


def _overlapping_groups(px: np.ndarray) -> list[list[int]]:
    """The groups of two or more markers ``px`` (``(x, y, radius)`` rows) linked by markers
    that overlap (single linkage)."""
    parent = list(range(len(px)))

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i

    for a in range(len(px)):
        for b in range(a + 1, len(px)):
            if _overlap(px, a, b):
                parent[root(a)] = root(b)
    groups: dict[int, list[int]] = {}
    for a in range(len(px)):
        groups.setdefault(root(a), []).append(a)
    return [g for g in groups.values() if len(g) > 1]


_INSET_SIZES = tuple(sorted(((w, h) for w in (0.5, 0.44, 0.38, 0.32, 0.26)
                            for h in (0.5, 0.44, 0.38, 0.32, 0.26) if 0.75 <= w / h <= 1.35),
                           key=lambda wh: -wh[0] * wh[1]))  # fmt: skip
"""Inset widths and heights tried (axes fraction), the largest that finds a free place."""
_TICK_ROOM = (0.09, 0.065)
"""Room (axes fraction) left of and below an inset for its tick labels."""


def _fraction(ax, points) -> np.ndarray:
    """``(x, y)`` data points in axes fraction."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.column_stack([(p[:, 0] - x0) / (x1 - x0), (p[:, 1] - y0) / (y1 - y0)])


def _free_place(ax, obstacles, keep_clear, near):
    """The largest inset place ``(x, y, w, h)`` (axes fraction) whose box with its tick
    labels holds none of ``obstacles`` (data ``(x, y)``) and meets none of the boxes
    ``keep_clear`` (axes fraction ``u0, u1, v0, v1``); of those, the nearest to the box
    ``near``. None when there is none."""
    obs = _fraction(ax, obstacles)
    for w, h in _INSET_SIZES:
        best, best_d = None, math.inf
        for x in np.arange(_TICK_ROOM[0] + 0.01, 0.98 - w + 1e-9, 0.02):
            for y in np.arange(_TICK_ROOM[1] + 0.01, 0.97 - h + 1e-9, 0.02):
                lo_x, lo_y = x - _TICK_ROOM[0] - 0.02, y - _TICK_ROOM[1] - 0.02
                hi_x, hi_y = x + w + 0.02, y + h + 0.02
                if np.any((obs[:, 0] >= lo_x) & (obs[:, 0] <= hi_x) & (obs[:, 1] >= lo_y)
                          & (obs[:, 1] <= hi_y)):  # fmt: skip
                    continue
                if any(not (b[1] < lo_x or b[0] > hi_x or b[3] < lo_y or b[2] > hi_y)
                       for b in keep_clear):  # fmt: skip
                    continue
                d = math.hypot(x + w / 2 - (near[0] + near[1]) / 2,
                               y + h / 2 - (near[2] + near[3]) / 2)  # fmt: skip
                if d < best_d:
                    best, best_d = (float(x), float(y), w, h), d
        if best is not None:
            return best
    return None


def _zoom_box(ax, members) -> tuple[float, float, float, float]:
    """Data ``x0, x1, y0, y1`` around the points ``members`` with a margin."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    xs, ys = [p[0] for p in members], [p[1] for p in members]
    dx = max(max(xs) - min(xs), 0.02 * (x1 - x0))
    dy = max(max(ys) - min(ys), 0.02 * (y1 - y0))
    return min(xs) - 0.2 * dx, max(xs) + 0.2 * dx, min(ys) - 0.2 * dy, max(ys) + 0.2 * dy


def _curve_samples(curve, n: int = 40) -> list[tuple[float, float]]:
    """Points along the constant-voltage curve (an inset must not hide it)."""
    if curve is None or len(curve[0]) < 2:
        return [] if curve is None else list(zip(*curve, strict=True))
    x, y = np.asarray(curve[0]), np.asarray(curve[1])
    s = np.linspace(0.0, 1.0, n)[:, None]
    xs = (x[:-1] + s * (x[1:] - x[:-1])).ravel()
    ys = (y[:-1] + s * (y[1:] - y[:-1])).ravel()
    return list(zip(xs, ys, strict=True))


MAX_INSETS = 3
"""Insets per panel at most (one per group of overlapping markers, the largest first)."""


def _inset_plans(ax, laws, obstacles) -> list:
    """Where to enlarge each group of overlapping markers of ``laws`` (``(x, y, marker size
    [pt])``; groups whose boxes meet are one): ``[(zoom, place)]`` (data box ``x0, x1, y0,
    y1``, inset place ``x, y, w, h`` in axes fraction, free of the laws, of the data points
    ``obstacles``, of every box and of the other insets), the largest group first; empty when
    no markers overlap. With no free place for the first, the view is extended upwards to
    make one at the upper left; a later group without a place is left out."""
    laws = [p for p in laws if _in_view(ax, p)]
    merged = _overlapping_groups(_pixels(ax, laws))
    if not merged:
        return []
    frame = ax.get_window_extent()

    def separated(members) -> bool:  # no overlap in an inset of middle size of their box
        z = _zoom_box(ax, [laws[i] for i in members])
        w, h = _INSET_SIZES[len(_INSET_SIZES) // 2]
        shown = [p for p in laws if z[0] <= p[0] <= z[1] and z[2] <= p[1] <= z[3]]
        px = np.array([((p[0] - z[0]) / (z[1] - z[0]) * w * frame.width,
                        (p[1] - z[2]) / (z[3] - z[2]) * h * frame.height,
                        0.5 * p[2] * ax.figure.dpi / 72.0 + 1.0) for p in shown])  # fmt: skip
        return not _overlapping_groups(px)

    joined = True
    while joined:  # two groups share an inset when it still separates every marker
        joined = False
        for a in range(len(merged)):
            for b in range(a + 1, len(merged)):
                if separated(merged[a] + merged[b]):
                    merged[a] += merged.pop(b)
                    joined = True
                    break
            if joined:
                break
    merged.sort(key=len, reverse=True)
    every = [(p[0], p[1]) for p in laws] + list(obstacles)
    zooms = [_zoom_box(ax, [laws[i] for i in m]) for m in merged[:MAX_INSETS]]

    def frac_box(z):
        (u0, v0), (u1, v1) = _fraction(ax, [(z[0], z[2]), (z[1], z[3])])
        return u0, u1, v0, v1

    if _free_place(ax, every, [frac_box(z) for z in zooms], frac_box(zooms[0])) is None:
        y0, y1 = ax.get_ylim()  # make room at the upper left for the smallest inset
        top = max(p[1] for p in every if _in_view(ax, p))
        bottom = 0.97 - _INSET_SIZES[-1][1] - _TICK_ROOM[1] - 0.04
        ax.set_ylim(y0, y0 + (top - y0) / bottom)
    plans: list = []
    taken: list = []
    for zoom in zooms:
        clear = [frac_box(z) for z in zooms] + taken
        place = _free_place(ax, every, clear, frac_box(zoom))
        if place is None:
            continue
        plans.append((zoom, place))
        x, y, w, h = place
        taken.append((x - _TICK_ROOM[0], x + w, y - _TICK_ROOM[1], y + h))
    return plans


def _add_inset(ax, zoom, rect, marks, curve, letter: str = ""):
    """The inset at ``rect`` (axes fraction) showing the data box ``zoom`` (``x0, x1, y0,
    y1``), framed on the panel (no connectors: they would cross markers); ``letter`` names
    the inset in its upper left corner (the box gets it from :func:`_plane`)."""
    inset = ax.inset_axes(rect)
    inset.set_in_layout(False)  # inside the panel: the layout need not make room for it
    _draw_points(inset, marks, curve)
    inset.set_xlim(zoom[0], zoom[1])
    inset.set_ylim(zoom[2], zoom[3])
    inset.tick_params(labelsize=6)
    inset.grid(alpha=0.3)
    inset.set_facecolor("white")
    for spine in inset.spines.values():
        spine.set_edgecolor("0.35")
    ax.indicate_inset((zoom[0], zoom[2], zoom[1] - zoom[0], zoom[3] - zoom[2]),
                      edgecolor="0.35", alpha=0.9, lw=0.8, zorder=6)  # fmt: skip
    if letter:  # several insets: each and its box named
        inset.text(0.03, 0.97, letter, transform=inset.transAxes, ha="left", va="top",
                   fontsize=8, fontweight="bold", color="0.25")  # fmt: skip
    return inset


_OFFSETS = ((5, 0, "left", "center"), (4, 4, "left", "bottom"), (4, -4, "left", "top"),
            (-5, 0, "right", "center"), (-4, 4, "right", "bottom"), (-4, -4, "right", "top"),
            (0, 6, "center", "bottom"), (0, -6, "center", "top"))  # fmt: skip
"""Where a label may go: offset [pt] from the edge of its point's marker, alignment."""


def _boxes_meet(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _place_labels(ax, labelled, points, avoid, renderer) -> list:
    """Annotate each ``(x, y, text)`` of ``labelled`` next to its point where the text covers
    no marker of ``points`` (``(x, y, marker size [pt])``), no box of ``avoid`` (display
    ``(x0, y0, x1, y1)``) and no other label, inside the panel; a label that fits nowhere is
    left out. Returns the annotations."""
    px = _pixels(ax, points)
    boxes = [(x - r, y - r, x + r, y + r) for x, y, r in px] + list(avoid)
    frame = ax.get_window_extent(renderer)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    out = []
    for x, y, text in labelled:
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            continue
        ann = ax.annotate(text, (x, y), xytext=(0, 0), textcoords="offset points", fontsize=7,
                          color="0.3", annotation_clip=False)  # fmt: skip
        ann.set_in_layout(False)
        r = 0.5 * _CURVE_MS + 1.0  # [pt] off the edge of the point's own marker
        for dx, dy, ha, va in _OFFSETS:
            ann.xyann = (dx + np.sign(dx) * r, dy + np.sign(dy) * r)
            ann.set_ha(ha)
            ann.set_va(va)
            e = ann.get_window_extent(renderer)
            box = (e.x0, e.y0, e.x1, e.y1)
            inside = (frame.x0 <= box[0] and box[2] <= frame.x1 and frame.y0 <= box[1]
                      and box[3] <= frame.y1)  # fmt: skip
            if inside and not any(_boxes_meet(box, b) for b in boxes):
                boxes.append(box)
                out.append(ann)
                break
        else:
            ann.remove()
    return out


def _plane(results: BenchmarkResults) -> Figure:
    """The laws on the comfort / road-holding plane, one panel per road: a unique colour-marker
    pair per law (in the legend), the passive constant-voltage curve with its voltages where
    they cover no marker, and an inset for each group of overlapping markers (up to
    :data:`MAX_INSETS`; several are lettered, with their frames)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    comfort = results.config.comfort
    summ = results.summary()
    roads = road_names(results)
    cols = min(3, len(roads))
    rows = math.ceil(len(roads) / cols)
    fig = Figure(figsize=(6.0 * cols + 2.8, 5.0 * rows), layout="constrained")
    renderer = FigureCanvasAgg(fig).get_renderer()
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    style = law_styles([c for c in summ if c != BOUND])
    handles, curve_handle = {}, {}
    panels = []
    for ax, road in zip(axes, roads, strict=False):
        marks = []
        for ctrl, by_road in summ.items():
            c = by_road.get(road)
            if not c or math.isnan(c[comfort]["mean"]):
                continue
            m = {"x": c["tyre_load"]["mean"], "y": c[comfort]["mean"], "label": ctrl}
            if ctrl == BOUND:
                m.update(marker="*", color="gold", ms=_BOUND_MS, zorder=5,
                         label="the bound (optimal-preview)")  # fmt: skip
            else:
                color, marker = style[ctrl]
                m.update(marker=marker, color=color, ms=_MS, zorder=3)
            marks.append(m)
        for m in marks:
            handles[m["label"]] = Line2D([], [], ls="", marker=m["marker"], color=m["color"],
                                         ms=min(m["ms"], 10), mec="k", mew=0.5)  # fmt: skip
        curve, labelled = None, []
        by_v = results.curve.get(road, {})
        if by_v:
            vs = sorted(by_v)
            curve = ([float(np.mean([p[1] for p in by_v[v]])) for v in vs],
                     [float(np.mean([p[0] for p in by_v[v]])) for v in vs])  # fmt: skip
            labelled = [(x, y, f"{v:g} V") for x, y, v in zip(*curve, vs, strict=True)]
            step = f" (step {vs[1] - vs[0]:g} V)" if len(vs) > 1 else ""
            curve_handle[f"passive damper at constant voltage {vs[0]:g}..{vs[-1]:g} V{step}"] = (
                Line2D([], [], color="0.55", lw=1.2, marker=".", ms=_CURVE_MS))  # fmt: skip
        _draw_points(ax, marks, curve)
        points = [(m["x"], m["y"], m["ms"]) for m in marks]
        xs = [m["x"] for m in marks] + ([curve[0][0]] if curve else [])
        ys = [m["y"] for m in marks] + ([curve[1][0]] if curve else [])
        if xs:  # zoom on the laws (the constant-voltage curve runs off to the top right)
            dx = max(xs) - min(xs) or 0.05 * abs(max(xs)) or 1e-3  # (one point; at 0: a
            dy = max(ys) - min(ys) or 0.05 * abs(max(ys)) or 1e-3  # road not yet reached)
            ax.set_xlim(min(xs) - 0.12 * dx, max(xs) + 0.12 * dx)
            ax.set_ylim(min(ys) - 0.12 * dy, max(ys) + 0.12 * dy)
        if curve:
            points += [(x, y, _CURVE_MS) for x, y in zip(*curve, strict=True)]
        ax.set_title(road)
        quarter = results.config.car.name == "quarter"
        ax.set_xlabel("RMS dynamic tyre load / static load [-]" if quarter else
                      "worst wheel's RMS dynamic tyre load / static load [-]")  # fmt: skip
        ax.set_ylabel("a_w (ISO 2631-1) [m/s$^2$]" if quarter else
                      "driver's seat a_v (ISO 2631-1) [m/s$^2$]")  # fmt: skip
        ax.grid(alpha=0.3)
        panels.append((ax, marks, curve, points, labelled))
    for ax in axes[len(roads) :]:
        ax.set_visible(False)
    bound = [k for k in handles if k not in style]  # the bound: after the laws
    order = [k for k in style if k in handles] + bound
    handles = {k: handles[k] for k in order} | curve_handle
    fig.legend(list(handles.values()), list(handles), loc="outside right center", fontsize=8)
    fig.suptitle("Comfort versus road holding: lower left is better (means over seeds)")
    fig.draw_without_rendering()  # the layout: where each marker lands
    insets = {}
    for ax, marks, curve, _, labelled in panels:
        laws = [(m["x"], m["y"], m["ms"]) for m in marks]
        plans = _inset_plans(ax, laws, _curve_samples(curve))
        letters = "abc" if len(plans) > 1 else ("", "", "")
        insets[ax] = [_add_inset(ax, zoom, place, marks, curve, letter)
                      for (zoom, place), letter in zip(plans, letters, strict=False)]  # fmt: skip
        if len(plans) > 1:  # each box named next to its upper left corner
            labelled += [(z[0], z[3], letter) for (z, _), letter in zip(plans, letters,
                                                                         strict=False)]  # fmt: skip
    fig.draw_without_rendering()  # the insets' places (outside the layout: nothing moves)
    for ax, _, _, points, labelled in panels:
        avoid = []
        for inset in insets[ax]:
            e = inset.get_tightbbox(renderer)
            avoid.append((e.x0, e.y0, e.x1, e.y1))
            _place_labels(inset, [lab for lab in labelled if lab[2].endswith(" V")], points, [],
                          renderer)  # fmt: skip
        _place_labels(ax, labelled, points, avoid, renderer)
    return fig


def _gain(fr, key: str) -> np.ndarray:
    return fr.channels[key] if key in fr.channels else getattr(fr, key)


def _frequency(results: BenchmarkResults, key: str, label: str) -> Figure:
    """The gains of each controller against passive, one panel per controller (shared axes:
    the lowest panel of each column carries the frequency axis)."""
    names = [n for n in results.frequency if n != "passive"]
    cols = min(4, max(1, len(names)))
    rows = max(1, math.ceil(len(names) / cols))
    fig = Figure(figsize=(3.6 * cols, 2.9 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False, sharex=True,
                                      sharey=True)).ravel()  # fmt: skip
    ref = results.frequency.get("passive")
    for i, (ax, name) in enumerate(zip(axes, names, strict=False)):
        fr = results.frequency[name]
        ax.loglog(fr.f, _gain(fr, key), color="C0", lw=1.8, label=name)
        if ref is not None:  # dashed on top: visible also where the law's gain is passive's
            ax.loglog(ref.f, _gain(ref, key), "--", color="0.4", lw=1.0, label="passive")
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        if i % cols == 0:
            ax.set_ylabel(label, fontsize=8)
        if i + cols >= len(names):  # the lowest panel of its column: sharex hid its ticks
            ax.tick_params(axis="x", which="both", labelbottom=True)
            ax.set_xlabel("road frequency [Hz]", fontsize=8)
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    from matplotlib.lines import Line2D

    key_lines = [Line2D([], [], color="C0", lw=1.8, label="the controller of the panel")]
    if ref is not None:
        key_lines.append(Line2D([], [], ls="--", color="0.4", lw=1.0, label="passive"))
    fig.legend(handles=key_lines, loc="outside lower center", ncol=2, fontsize=8)  # off the data
    quarter = results.config.car.name == "quarter"
    what = FREQUENCY_WHAT[key] if quarter or key not in _VEHICLE_WHAT else _VEHICLE_WHAT[key]
    roads = "" if quarter else ("\nthe rear wheels wheelbase / speed later" + (
        ", the right track half a period behind the left" if key in ("roll", "seat_roll")
        else ""))  # fmt: skip
    fig.suptitle(f"Steady-state gain of {what}, each controller against passive\non sinusoidal "
                 f"roads of road-velocity amplitude {ROAD_VELOCITY:g} m/s{roads}",
                 fontsize=10)  # fmt: skip
    return fig


FREQUENCY_LABELS = {"acc": "RMS x2'' / RMS d [1/s$^2$]",
                    "tyre": "RMS tyre load / static, per m of road [1/m]",
                    "pitch": "RMS pitch'' / RMS d [rad/(s$^2$ m)]",
                    "roll": "RMS roll'' / RMS d [rad/(s$^2$ m)]"}  # fmt: skip
"""The y label of each frequency-response figure (the gains of
:class:`~semiactive.studies.frequency.FrequencyResponse`)."""
FREQUENCY_WHAT = {"acc": "body acceleration", "tyre": "dynamic tyre load",
                  "pitch": "pitch acceleration", "roll": "roll acceleration"}  # fmt: skip
_VEHICLE_WHAT = {"acc": "the driver's seat's vertical acceleration",
                 "tyre": "the worst wheel's dynamic tyre load"}  # fmt: skip
_VEHICLE_LABELS = {"acc": "RMS seat accel. / RMS d [1/s$^2$]",
                   "tyre": "worst RMS tyre load / static per m [1/m]"}  # fmt: skip


def benchmark_figure_objects(results: BenchmarkResults) -> dict[str, Figure]:
    """``{file name: figure}``: the plane and, if measured, the frequency responses."""
    figs = {"plane.png": _plane(results)}
    if results.frequency:
        quarter = results.config.car.name == "quarter"
        labels = FREQUENCY_LABELS if quarter else {**FREQUENCY_LABELS, **_VEHICLE_LABELS}
        keys = ["acc", "tyre"] + [k for k in ("pitch", "roll") if any(
            k in fr.channels for fr in results.frequency.values())]  # fmt: skip
        for key in keys:
            figs[f"frequency_{key}.png"] = _frequency(results, key, labels[key])
    return figs


def benchmark_figures(results: BenchmarkResults) -> dict[str, bytes]:
    """``{file name: PNG bytes}`` of :func:`benchmark_figure_objects`."""
    return {name: figure_png(fig) for name, fig in benchmark_figure_objects(results).items()}


def benchmark_captions(results: BenchmarkResults) -> dict[str, str]:
    """A caption per figure of :func:`benchmark_figures`: what is plotted, with units."""
    seeds = results.config.seeds
    over = f"the mean over {seeds} seeds of the random roads" if seeds > 1 else "one seed"
    volts = sorted({v for by_v in results.curve.values() for v in by_v})
    curve = (f" The grey curve: passive dampers at constant voltages {volts[0]:g} to "
             f"{volts[-1]:g} V (labelled where no marker is)." if volts else "")  # fmt: skip
    bound = (" The gold star: the bound (optimal-preview), where it is computed."
             if BOUND in results.runs else "")  # fmt: skip
    bump = "; the bump is deterministic: one run" if "bump" in results.config.roads else ""
    quarter = results.config.car.name == "quarter"
    where = "body" if quarter else "vertical driver's seat"
    wheel = "" if quarter else " of the worst wheel"
    comfort = ("frequency-weighted RMS body acceleration a_w [m/s^2]" if quarter else
               "point vibration total value a_v [m/s^2] at the driver's seat (its vertical "
               "Wk-weighted acceleration with the We-weighted pitch and roll times their axis "
               "factors)")  # fmt: skip
    per = (f"on sinusoidal roads of road-velocity amplitude {ROAD_VELOCITY:g} m/s, against the "
           "road frequency [Hz] (log-log), one panel per controller (blue) with passive (grey, "
           "dashed)")  # fmt: skip
    return {
        "plane.png": "Comfort against road holding, one panel per road: the ISO 2631-1 "
        f"{comfort} against the RMS dynamic tyre "
        f"load over the static load [-]{wheel} of every controller ({over}{bump}). Lower left is "
        f"better; each law has its own colour and marker (legend).{curve}{bound} Where "
        "markers would overlap, an inset enlarges the framed region (several insets: named "
        "a, b, c with their frames).",
        "frequency_acc.png": f"Steady-state gain of the {where} acceleration, RMS "
        f"{'x2' if quarter else 'seat'}'' / RMS d [1/s^2] (d: the road displacement), {per}.",
        "frequency_tyre.png": "Steady-state gain of the dynamic tyre load, its RMS over the "
        f"static load per metre of road displacement [1/m]{wheel}, {per}.",
        "frequency_pitch.png": "Steady-state gain of the pitch acceleration, RMS pitch'' / "
        f"RMS d [rad/(s^2 m)] (the rear wheels meet the road wheelbase / speed later), {per}.",
        "frequency_roll.png": "Steady-state gain of the roll acceleration, RMS roll'' / RMS d "
        f"[rad/(s^2 m)] (the right track half a period behind the left), {per}.",
    }


_CONFIG_ROWS = {
    "controllers": ("controllers", "", "the laws compared; optimal-preview is the bound"),
    "roads": ("roads", "", "paper: its four stages; iso-A..iso-H at 20 m/s; bump"),
    "seeds": ("seeds", "-", "the random roads run with seeds 0 .. seeds - 1"),
    "duration": ("duration", "s", "of the ISO roads and the bump (the paper road runs 22 s)"),
    "dt": ("integration step dt", "s", ""),
    "control_dt": ("control period", "s", "the controllers decide every control_dt (held)"),
    "delay": ("delay", "s", "from a decision to its command at the damper"),
    "step_check": ("step check", "", "a sample of the runs repeated at dt / 2"),
    "step_tolerance": ("step tolerance", "-", "a larger change with dt / 2 is flagged"),
    "bound_roads": ("bound computed on", "", "roads the bound optimal-preview is solved on"),
    "n_freqs": ("frequencies", "-", "of the frequency responses over 0.5-25 Hz (0: none)"),
}
"""Name, unit and meaning of each key of :meth:`BenchmarkConfig.to_dict` in the report."""


def _value_text(v) -> str:
    if isinstance(v, (list, tuple)):
        return ", ".join(_value_text(x) for x in v) or "none"
    if isinstance(v, dict):
        return "; ".join(f"{k} = {_value_text(x)}" for k, x in v.items()) or "none"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def config_table_html(results: BenchmarkResults) -> str:
    """The configuration as an HTML table: setting, value, unit, meaning."""
    rows = []
    for key, value in results.config.to_dict().items():
        name, unit, meaning = _CONFIG_ROWS.get(key, (key, "", ""))
        text = _value_text(value)
        if key == "bound_roads" and BOUND not in results.config.controllers:
            text = "not run (optimal-preview is not among the controllers)"
        rows.append((name, text, unit, meaning))
    return table(rows, head=("setting", "value", "unit", "meaning"), css_class="config")


def benchmark_html(results: BenchmarkResults, md: str, figs: dict[str, bytes]) -> str:
    """A self-contained page (figures embedded, a caption each): the configuration, the
    tables, the figures; headings h1 > h2 > h3."""
    captions = benchmark_captions(results)
    fails = "".join(f"<li>{html.escape(c)} on {html.escape(r)}: {html.escape('; '.join(v))}</li>"
                    for c, by in results.failures.items() for r, v in by.items())  # fmt: skip
    car = results.config.car.name
    if car == "quarter":
        what = ("ISO 2631-1 a_w and VDV of the body acceleration, RMS dynamic tyre load over the "
                "static load, suspension deflection")  # fmt: skip
    else:
        what = ("ISO 2631-1 a_w and VDV of the vertical acceleration at the driver's seat, pitch "
                "and roll a_w (We, axis factors 0.40 and 0.63 m/rad) and the point vibration "
                "total value a_v; the largest RMS dynamic tyre load over the static load of the "
                "wheels and the largest suspension deflection of the dampers")  # fmt: skip
    intro = (
        f"<p>{car.capitalize()} car and the identified MR damper; {what}, coil power "
        f"v^2/R ({DEFAULT_RESISTANCE:g} ohm). The run took {results.seconds:.0f} s.</p>"
    )
    return page("semiactive: benchmark", "Semi-active control laws against the optimal bound", [
        intro, "<h2>Configuration</h2>", config_table_html(results),
        f"<h2>Failed runs</h2><ul>{fails}</ul>" if fails else "",
        "<h2>Results</h2>", "<p>Per road, the controllers ranked by their mean a_w (mean ± std "
        "over the seeds where there\nare several).</p>", markdown_html(md),
        "<h2>Figures</h2>", figures(figs, lambda name: captions.get(name, name)),
    ], style=STYLE)  # fmt: skip
