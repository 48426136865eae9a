"""The designer's control over cuts (paper section 4.4), read from a YAML file (``fab design --constraints``).

Example::

    forbidden:                 # no cut edge touches these vertices
      - sphere: {center: [0, 0.1, 0.4], radius: 0.05}
      - vertices: [12, 13, 14]
    preferred:                 # cut here first: score x weight, Dijkstra edges x 1 / weight
      - box: {min: [-1, -1, 0], max: [1, 0, 1]}
        weight: 3
    edge_weights:              # Dijkstra edge weights x weight for edges in the region (paper 4.4, item 3)
      - faces: [100, 101, 102]
        weight: 10
    cuts:                      # cuts picked by hand, input vertex ids, applied before any other
      - edges: [[5, 6], [6, 7]]
      - path: [20, 21, 22]

A region is one selector: ``vertices``, ``faces`` (their corners), ``sphere`` {center, radius} or ``box``
{min, max} in model coordinates. A vertex that does not exist, a region that selects nothing, or a key nobody
reads is a DesignError naming the file and the entry.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from design.config_keys import check_keys, load_yaml
from design.errors import DesignError

TOP_KEYS = ("forbidden", "preferred", "edge_weights", "cuts")
SELECTORS = ("vertices", "faces", "sphere", "box")
REGION_KEYS = SELECTORS + ("weight",)


@dataclass(frozen=True)
class CutConstraints:
    """Per input vertex: forbidden (n,) bool, preference (n,) score factor, edge_weight (n,) Dijkstra factor;
    manual cuts as a list of (k, 2) input-vertex edge arrays."""

    forbidden: np.ndarray
    preference: np.ndarray
    edge_weight: np.ndarray
    manual_cuts: list = field(default_factory=list)

    @staticmethod
    def none(n: int) -> "CutConstraints":
        return CutConstraints(np.zeros(n, dtype=bool), np.ones(n), np.ones(n), [])


def _vector(value, where, name):
    try:
        a = np.asarray(value, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (3,):
        raise DesignError(f"{where}: '{name}' must be three numbers [x, y, z], got {value!r}")
    return a


def _ids(value, limit, where, what):
    try:
        flat = np.asarray(value, dtype=object).ravel()
    except (TypeError, ValueError):
        flat = None
    # YAML gives ints, floats (1.5, .inf, .nan) and bools (true): only ints are ids
    if flat is None or not all(isinstance(x, int) and not isinstance(x, bool) for x in flat):
        raise DesignError(f"{where}: '{what}' must be a list of integer ids, got {value!r}")
    bad = [x for x in flat if not 0 <= x < limit]
    if bad:
        noun = "vertex" if what == "vertices" else "face"
        raise DesignError(f"{where}: {noun} {bad[0]} does not exist (the mesh has {limit} {what}, "
                          f"ids 0 to {limit - 1})")
    return np.asarray(value, dtype=np.int64).ravel()


def _no_ids(where, kind, no_ids):
    return DesignError(f"{where}: '{kind}' names ids of the input mesh, which {no_ids}; select by sphere or box "
                       f"instead, or keep every face with --max-faces 0")


def select_region(entry, V: np.ndarray, F: np.ndarray, where: str, no_ids: str | None = None) -> np.ndarray:
    """(n,) bool: the input vertices a region entry selects. ``no_ids``: why vertex and face ids are refused."""
    if not isinstance(entry, dict):
        raise DesignError(f"{where}: a region must be a mapping with one of {', '.join(SELECTORS)}")
    check_keys(entry, REGION_KEYS, where)
    sel = [k for k in SELECTORS if k in entry]
    if len(sel) != 1:
        raise DesignError(f"{where}: a region needs exactly one of {', '.join(SELECTORS)}, got {sel or 'none'}")
    kind, val = sel[0], entry[sel[0]]
    mask = np.zeros(len(V), dtype=bool)
    if no_ids and kind in ("vertices", "faces"):
        raise _no_ids(where, kind, no_ids)
    if kind == "vertices":
        mask[_ids(val, len(V), where, "vertices")] = True
    elif kind == "faces":
        mask[F[_ids(val, len(F), where, "faces")].ravel()] = True
    elif kind == "sphere":
        if not isinstance(val, dict) or set(val) - {"center", "radius"} or "radius" not in val:
            raise DesignError(f"{where}: sphere needs {{center: [x, y, z], radius: r}}, got {val!r}")
        c = _vector(val.get("center"), where, "center")
        r = val["radius"]
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not 0 < r < np.inf:
            raise DesignError(f"{where}: sphere radius must be a positive number, got {r!r}")
        mask = np.linalg.norm(V - c, axis=1) <= float(r)
    else:
        if not isinstance(val, dict) or set(val) != {"min", "max"}:
            raise DesignError(f"{where}: box needs {{min: [x, y, z], max: [x, y, z]}}, got {val!r}")
        lo, hi = _vector(val["min"], where, "min"), _vector(val["max"], where, "max")
        mask = ((V >= lo) & (V <= hi)).all(axis=1)
    if not mask.any():
        raise DesignError(f"{where}: the {kind} region selects no vertex of the mesh")
    return mask


def _weight(entry, where, default):
    w = entry.get("weight", default)
    try:
        w = float(w)
    except (TypeError, ValueError):
        raise DesignError(f"{where}: weight must be a number, got {w!r}") from None
    if not 0 < w < np.inf:
        raise DesignError(f"{where}: weight must be a positive, finite number, got {w}")
    return w


def _manual_cut(entry, n, where, no_ids=None):
    if isinstance(entry, dict):
        check_keys(entry, ("edges", "path"), where)
    if not isinstance(entry, dict) or len(entry) != 1:
        raise DesignError(f"{where}: a cut is {{edges: [[a, b], ...]}} or {{path: [a, b, c, ...]}}")
    key, val = next(iter(entry.items()))
    if no_ids:
        raise _no_ids(where, key, no_ids)
    ids = _ids(val, n, where, "vertices")
    if key == "edges":
        if len(ids) % 2 or not len(ids):
            raise DesignError(f"{where}: edges must be pairs [a, b], got {val!r}")
        return ids.reshape(-1, 2)
    if len(ids) < 2:
        raise DesignError(f"{where}: a path needs at least two vertices, got {val!r}")
    return np.column_stack([ids[:-1], ids[1:]])


def parse_constraints(data, V: np.ndarray, F: np.ndarray, source: str = "constraints",
                      no_ids: str | None = None) -> CutConstraints:
    """Build CutConstraints from parsed YAML ``data`` for the input mesh (V, F).

    ``no_ids``, when given, says why (V, F) has other ids than the user's mesh (it was simplified): then vertex and
    face selectors and hand-picked cuts are refused with that reason, and only geometric selectors work.
    """
    n = len(V)
    out = CutConstraints.none(n)
    if data is None:
        return out
    if not isinstance(data, dict):
        raise DesignError(f"{source}: the top level must be a mapping with keys {', '.join(TOP_KEYS)}")
    check_keys(data, TOP_KEYS, source)
    forbidden, pref, ew = out.forbidden.copy(), out.preference.copy(), out.edge_weight.copy()
    for name in ("forbidden", "preferred", "edge_weights"):
        entries = data.get(name) or []
        if not isinstance(entries, list):
            raise DesignError(f"{source}: '{name}' must be a list of regions")
        for i, entry in enumerate(entries):
            where = f"{source}: {name}[{i}]"
            mask = select_region(entry, V, F, where, no_ids)
            if name == "forbidden":
                if "weight" in entry:
                    raise DesignError(f"{where}: a forbidden region takes no weight")
                forbidden |= mask
            elif name == "preferred":
                w = _weight(entry, where, 2.0)
                pref[mask] *= w
                ew[mask] /= w
            else:
                if "weight" not in entry:
                    raise DesignError(f"{where}: an edge_weights entry needs a weight")
                ew[mask] *= _weight(entry, where, 1.0)
    cuts = data.get("cuts") or []
    if not isinstance(cuts, list):
        raise DesignError(f"{source}: 'cuts' must be a list")
    manual = [_manual_cut(c, n, f"{source}: cuts[{i}]", no_ids) for i, c in enumerate(cuts)]
    for i, c in enumerate(manual):
        if forbidden[c.ravel()].any():
            v = int(c.ravel()[forbidden[c.ravel()]][0])
            raise DesignError(f"{source}: cuts[{i}] touches vertex {v} of a forbidden region")
    return CutConstraints(forbidden, pref, ew, manual)


def load_constraints(path, V: np.ndarray, F: np.ndarray, no_ids: str | None = None) -> CutConstraints:
    """Read a constraints YAML file for the input mesh (V, F); ``no_ids`` as in :func:`parse_constraints`.

    Raises
    ------
    DesignError
        For a file that cannot be read as YAML (:func:`design.config_keys.load_yaml`) or constraints that are
        not valid for the mesh (:func:`parse_constraints`).
    """
    return parse_constraints(load_yaml(path, "constraints file"), V, F, source=str(path), no_ids=no_ids)
