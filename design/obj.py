"""The OBJ text format as the design bundle uses it (docs/bundle-format.md): vertices and triangles, order kept.

:func:`parse_obj` reads OBJ text (``v`` and ``f`` lines; polygons fan-triangulated, ``v/vt/vn`` indices and
negative indices accepted, everything else skipped) and refuses a malformed one in one line naming the file and
line; :func:`read_obj` reads a file with it; :func:`write_obj` writes one.
"""

from __future__ import annotations

import pathlib

import numpy as np

from design.errors import DesignError


def parse_obj(text: str, where="OBJ") -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of OBJ ``text``, vertex order kept.

    Parameters
    ----------
    text : str
        The file's text.
    where : str or path
        The file, for the messages.

    Returns
    -------
    V : (n, 3) float64
        Vertices (a ``v`` line with fewer than three coordinates is padded with zeros).
    F : (m, 3) int64
        Triangles, 0-based; an ``f`` line of k > 3 vertices gives the fan of k - 2 triangles from its first.

    Raises
    ------
    DesignError
        On a malformed ``v`` or ``f`` line, a non-finite coordinate, or a face that refers to a vertex that does
        not exist.
    """
    verts, faces = [], []
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        try:
            if parts[0] == "v":
                verts.append([float(x) for x in parts[1:4]] + [0.0] * (3 - len(parts[1:4])))
            elif parts[0] == "f":
                ids = [int(p.split("/")[0]) for p in parts[1:]]
                ids = [i - 1 if i > 0 else len(verts) + i for i in ids]
                for j in range(1, len(ids) - 1):
                    faces.append([ids[0], ids[j], ids[j + 1]])
        except ValueError as exc:
            raise DesignError(f"{where}:{lineno}: malformed line {line.strip()!r}") from exc
    V = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        raise DesignError(f"{where}: vertex {int(np.flatnonzero(bad)[0]) + 1} has a non-finite coordinate "
                          f"(nan or inf)")
    if len(F) and (F.min() < 0 or F.max() >= len(V)):
        raise DesignError(f"{where}: a face refers to a vertex that does not exist")
    return V, F


def read_obj(path) -> tuple[np.ndarray, np.ndarray]:
    """:func:`parse_obj` of the UTF-8 file ``path``.

    Raises
    ------
    DesignError
        If the file cannot be read or is not UTF-8 text, or as :func:`parse_obj`.
    """
    path = pathlib.Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DesignError(f"cannot read {path}: {getattr(exc, 'strerror', None) or exc}") from None
    return parse_obj(text, path)


def write_obj(path, V: np.ndarray, F: np.ndarray, header: str = "", digits: int = 17) -> None:
    """Write vertices (n, 2) or (n, 3) (z = 0 for 2D) and triangles (m, 3) as OBJ, 1-based.

    ``header``: comment lines at the top; ``digits``: significant digits of the coordinates (17 keeps every
    float64 exactly).
    """
    V = np.asarray(V, dtype=np.float64)
    if V.ndim == 2 and V.shape[1] == 2:
        V = np.column_stack([V, np.zeros(len(V))])
    with open(path, "w") as fh:
        if header:
            fh.write("".join(f"# {line}\n" for line in header.splitlines()))
        np.savetxt(fh, V.reshape(-1, 3), fmt=f"v %.{digits}g %.{digits}g %.{digits}g")
        np.savetxt(fh, np.asarray(F, dtype=np.int64).reshape(-1, 3) + 1, fmt="f %d %d %d")
