"""Measured data that ships with the package.

:func:`utfsm` returns the 20 sinusoidal MR-damper tests of the UTFSM rig (Universidad Técnica
Federico Santa María, 2022; MIT licence, :func:`utfsm_licence`), from which the package's
default damper (``data/utfsm_lugre.toml``, the project's Table 1) was identified:
``semiactive identify --dataset utfsm``. The original text files are stored losslessly in one
xz-compressed tar archive (1.3 MB for 11 MB).
"""

from __future__ import annotations

import functools
import lzma
import tarfile
from importlib.resources import files

from semiactive.ident.rigdata import DEFAULT_RESISTANCE, RigTest, parse_utfsm

__all__ = ["DATASETS", "utfsm", "utfsm_files", "utfsm_licence", "load_dataset"]

DATASETS = {"utfsm": "the 20 UTFSM rig tests (25 mm at 0.1, 0.25, 0.5 Hz; 10 mm at 1 Hz; 0-1 A)"}
"""The datasets by name (``--dataset NAME``)."""
_ARCHIVE = "utfsm-tests.tar.xz"


@functools.cache
def utfsm_files() -> dict[str, str]:
    """The original files of the UTFSM tests, ``{file name: text}``, sorted by name."""
    with files("semiactive").joinpath("data", _ARCHIVE).open("rb") as raw:
        with lzma.open(raw) as xz, tarfile.open(fileobj=xz, mode="r|") as tar:
            out = {}
            for member in tar:
                if member.isfile() and member.name.endswith(".txt"):
                    data = tar.extractfile(member)
                    if data is not None:  # (a regular file always has its data)
                        out[member.name] = data.read().decode("utf-8")
    return dict(sorted(out.items()))


def utfsm(resistance: float = DEFAULT_RESISTANCE) -> list[RigTest]:
    """The 20 measured UTFSM tests as :class:`~semiactive.ident.rigdata.RigTest` (SI units; the coil
    current from each file's name, the voltage ``v = R i`` with ``R = resistance`` [ohm]).

    Examples
    --------
    >>> tests = utfsm()
    >>> len(tests), tests[0].name
    (20, '10mm1Hz0A.txt')
    """
    return [parse_utfsm(text.splitlines(), name, resistance=resistance)
            for name, text in utfsm_files().items()]  # fmt: skip


def utfsm_licence() -> str:
    """The data's licence (MIT) and its source, as shipped."""
    data = files("semiactive").joinpath("data")
    return (data / "utfsm-README.md").read_text(encoding="utf-8") + "\n" + (
        data / "utfsm-LICENSE").read_text(encoding="utf-8")  # fmt: skip


def load_dataset(name: str, resistance: float = DEFAULT_RESISTANCE) -> list[RigTest]:
    """The tests of the dataset ``name`` (:data:`DATASETS`)."""
    from semiactive.core.errors import InputError

    if name not in DATASETS:
        raise InputError(f"unknown dataset {name!r} (choose {', '.join(DATASETS)})")
    return utfsm(resistance)
