"""Named layouts of packed ``float64`` vectors.

Compiled kernels take flat arrays (parameters, state, measurements). A :class:`Layout` names
the fields of such a vector once: it gives each field's offset (module-level integer constants
that numba freezes into the kernels), packs a dict of values into a vector and unpacks it again,
so that no kernel or caller counts offsets by hand.

Examples
--------
>>> lay = Layout(gains=2, rate=1, cov=4)
>>> lay.size, lay.offset("rate"), lay.slice("cov")
(7, 2, slice(3, 7, None))
>>> p = lay.pack(gains=[1.0, 2.0], rate=5.0, cov=[0.0, 0.0, 0.0, 1.0])
>>> p.tolist()
[1.0, 2.0, 5.0, 0.0, 0.0, 0.0, 1.0]
>>> lay.unpack(p)["rate"]
5.0
"""

from __future__ import annotations

import numpy as np

__all__ = ["Layout"]


class Layout:
    """Fields of a packed vector, in order, each with its length.

    Parameters
    ----------
    **sizes : int
        ``name=length`` for each field, in the order they are packed (length >= 0).
    """

    def __init__(self, **sizes: int) -> None:
        self.sizes = dict(sizes)
        self.offsets: dict[str, int] = {}
        pos = 0
        for name, n in self.sizes.items():
            if not isinstance(n, int) or n < 0:
                raise ValueError(f"field {name!r}: length must be an int >= 0, got {n!r}")
            self.offsets[name] = pos
            pos += n
        self.size = pos

    def offset(self, name: str) -> int:
        """Index of the first element of ``name``."""
        return self.offsets[name]

    def slice(self, name: str) -> slice:
        """``slice`` of the field ``name``."""
        o = self.offsets[name]
        return slice(o, o + self.sizes[name])

    def names(self) -> list[str]:
        """One name per element: ``field`` for scalars, ``field[i]`` for vectors."""
        out = []
        for name, n in self.sizes.items():
            out += [name] if n == 1 else [f"{name}[{i}]" for i in range(n)]
        return out

    def pack(self, **values) -> np.ndarray:
        """A new vector with every field set; a missing or unknown field is an error."""
        missing = set(self.sizes) - set(values)
        unknown = set(values) - set(self.sizes)
        if missing or unknown:
            raise ValueError(f"pack: missing {sorted(missing)}, unknown {sorted(unknown)}")
        out = np.empty(self.size)
        for name, value in values.items():
            arr = np.asarray(value, dtype=float).ravel()
            if arr.size != self.sizes[name]:
                raise ValueError(f"pack: {name} needs {self.sizes[name]} values, got {arr.size}")
            out[self.slice(name)] = arr
        return out

    def unpack(self, vec) -> dict:
        """Fields of ``vec`` by name (floats for length-1 fields, arrays otherwise)."""
        vec = np.asarray(vec, dtype=float)
        if vec.shape != (self.size,):
            raise ValueError(f"unpack: expected shape ({self.size},), got {vec.shape}")
        return {
            name: (float(vec[self.offsets[name]]) if n == 1 else vec[self.slice(name)].copy())
            for name, n in self.sizes.items()
        }

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v}" for k, v in self.sizes.items())
        return f"Layout({inner})"
