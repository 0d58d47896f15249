"""The independent oracle of the coarse guide's abstraction (as
tests/support/reference_search.py is for the search): the numpy build the product
used before the core built it (cpp/src/block_abstraction.cpp,
``_core.BlockAbstraction``). Vectorised min-label propagation, crossings
sorted with lexsort: a different algorithm from the core's flood fill and
per-edge scan, with the same rules (docs/design.md section 8.5):

- ``label_components``: the nodes, numbered in the order of each component's
  first cell;
- ``chebyshev_gap``: free cells to the nearest wall (Chebyshev), capped;
- ``abstract_edges``: the edges (lo < hi) and their portals;
- ``representatives``: each node's representative cell;
- ``build``: all of them, as the core reports them.
"""

from __future__ import annotations

from typing import List, Tuple

import numpy as np

# Forward moves of a move rule: ((a rows, a cols), (b rows, b cols), dx, dy) per
# move, slices pairing every cell a with the cell b one move (dx, dy) away.
_Move = Tuple[Tuple[slice, slice], Tuple[slice, slice], int, int]


def _forward_moves(shape: Tuple[int, int], diagonal: str) -> List[_Move]:
    """The forward half of the moves of ``diagonal`` (east, south, and with
    diagonals south-east and south-west) as slice pairs over a map of ``shape``
    (h, w): each undirected move of the grid is one (a, b) pair of one entry."""
    h, w = shape
    moves = [(1, 0), (0, 1)]
    if diagonal != "never":
        moves += [(1, 1), (-1, 1)]
    pairs = []
    for dx, dy in moves:
        ya = slice(0, h - dy)
        yb = slice(dy, h)
        if dx >= 0:
            xa, xb = slice(0, w - dx), slice(dx, w)
        else:
            xa, xb = slice(-dx, w), slice(0, w + dx)
        pairs.append(((ya, xa), (yb, xb), dx, dy))
    return pairs


def _legal(free: np.ndarray, move: _Move, diagonal: str, r0: int, r1: int) -> np.ndarray:
    """Which a cells of rows r0..r1-1 have the legal move ``move`` (both cells
    free and, under no-corner-cut, both orthogonal cells of a diagonal too)."""
    (_, xa), (_, xb), dx, dy = move
    ok = free[r0:r1, xa] & free[r0 + dy : r1 + dy, xb]
    if dx != 0 and dy != 0 and diagonal == "no-corner-cut":
        # orthogonal cells: (xa + dx, ya) and (xa, ya + dy)
        ok &= free[r0:r1, xb] & free[r0 + dy : r1 + dy, xa]
    return ok


def _strip_rows(width: int, block: int) -> int:
    """Rows per strip of the build's per-cell work: whole block rows, ~64k cells.
    A component never leaves its block, so a strip holds whole nodes, and every
    crossing of one edge has its upper cell in one strip."""
    return block * max(1, (1 << 16) // max(1, width * block))


def label_components(occ: np.ndarray, block: int, diagonal: str) -> Tuple[np.ndarray, int, int]:
    """The abstract nodes: the free cells of each ``block`` x ``block`` block
    split into the components of the moves of ``diagonal`` that stay inside
    the block. Returns (label, n, rounds): label[y, x] = the node id of cell
    (x, y) (-1 on blocked cells), ids 0..n-1 numbered in the order of each
    component's first cell (row-major, strip by strip); rounds = the most
    rounds of min-label propagation a strip took."""
    h, w = occ.shape
    free = ~occ
    bw = (w + block - 1) // block
    row_block = (np.arange(h, dtype=np.int32) // block) * bw
    col_block = np.arange(w, dtype=np.int32) // block
    pairs = _forward_moves((h, w), diagonal)
    big = np.iinfo(np.int32).max

    # Min-label propagation over legal moves that stay inside one block;
    # converges within block*block rounds. A strip of whole block rows holds
    # whole components, so each strip is labelled on its own (strip-sized temporaries).
    def label_strip(y0: int, y1: int, first_id: int) -> Tuple[np.ndarray, int, int]:
        """(ids of rows y0..y1-1, -1 on blocked cells; components found; rounds)."""
        hs = y1 - y0
        lab = np.arange(y0 * w, y1 * w, dtype=np.int32).reshape(hs, w)
        blocked = occ[y0:y1]
        lab[blocked] = big
        inner = []
        for move in pairs:
            (_, xa), (_, xb), dx, dy = move
            if hs - dy <= 0:
                continue
            ok = _legal(free, move, diagonal, y0, y1 - dy)
            ok &= (row_block[y0 : y1 - dy] == row_block[y0 + dy : y1])[:, None]
            ok &= (col_block[xa] == col_block[xb])[None, :]
            inner.append((ok, (slice(0, hs - dy), xa), (slice(dy, hs), xb)))
        rounds = 0
        while True:
            rounds += 1
            changed = False
            for ok, a, b in inner:
                la, lb = lab[a], lab[b]
                m = np.minimum(la, lb)
                upd_a = ok & (m < la)
                upd_b = ok & (m < lb)
                if upd_a.any() or upd_b.any():
                    changed = True
                    la[upd_a] = m[upd_a]
                    lb[upd_b] = m[upd_b]
            if not changed:
                break
        # A component's label is its smallest cell index (its root); number
        # the roots in index order (what np.unique's inverse gave, without its sort).
        is_root = lab.ravel() == np.arange(y0 * w, y1 * w, dtype=np.int32)
        rank = np.cumsum(is_root, dtype=np.int32)
        rank += first_id - 1
        lab[blocked] = y0 * w
        lab -= y0 * w
        ids = rank[lab]
        ids[blocked] = -1
        return ids, int(np.count_nonzero(is_root)), rounds

    strip = _strip_rows(w, block)
    label = np.empty((h, w), dtype=np.int32)
    n = rounds = 0
    for y0 in range(0, h, strip):
        y1 = min(h, y0 + strip)
        label[y0:y1], found, r = label_strip(y0, y1, n)
        n += found
        rounds = max(rounds, r)
    return label, n, rounds


def abstract_edges(
    occ: np.ndarray, label: np.ndarray, n: int, block: int, diagonal: str, gap_map: np.ndarray
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The abstract edges and their portals: (lo, hi, portal), one row per edge
    with lo < hi, joined exactly when a free cell of one node has a legal move
    to a free cell of the other; portal[i] = (x_lo, y_lo, x_hi, y_hi), the
    crossing (cell in lo, cell in hi) with the most room (``gap_map``, the
    smaller of its two cells'), then the one nearest the middle of the
    crossings, then by y_hi, x_hi, y_lo, x_lo. Edges come strip by strip, in
    (lo, hi) order within a strip."""
    h, w = occ.shape
    free = ~occ
    pairs = _forward_moves((h, w), diagonal)

    def edges_of_strip(y0: int, y1: int):
        """(lo, hi, portal xy) of the edges whose crossings start in rows y0..y1-1, or None."""
        cols: List[List[np.ndarray]] = [[] for _ in range(7)]  # lo, hi, x_lo, y_lo, x_hi, y_hi, gap
        for move in pairs:
            a, b, dx, dy = move
            r1 = min(y1, h - dy)
            if r1 <= y0:
                continue
            xa = a[1]
            okc = _legal(free, move, diagonal, y0, r1)
            la = label[y0:r1, xa]
            lb = label[y0 + dy : r1 + dy, b[1]]
            m = okc & (la != lb)
            if not m.any():
                continue
            ry, rx = np.nonzero(m)
            la, lb = la[m], lb[m]
            ya_ = (ry + y0).astype(np.int32)
            xa_ = (rx + xa.start).astype(np.int32)
            yb_, xb_ = ya_ + dy, xa_ + dx
            swap = la > lb
            cols[0].append(np.where(swap, lb, la))
            cols[1].append(np.where(swap, la, lb))
            cols[2].append(np.where(swap, xb_, xa_))
            cols[3].append(np.where(swap, yb_, ya_))
            cols[4].append(np.where(swap, xa_, xb_))
            cols[5].append(np.where(swap, ya_, yb_))
            cols[6].append(np.minimum(gap_map[ya_, xa_], gap_map[yb_, xb_]))
        if not cols[0]:
            return None
        lo, hi, x_lo, y_lo, x_hi, y_hi, pg = (np.concatenate(c) for c in cols)
        eid_keys, eid = np.unique(lo.astype(np.int64) * n + hi, return_inverse=True)
        cnt_e = np.bincount(eid).astype(float)
        mx = (x_lo + x_hi) / 2.0
        my = (y_lo + y_hi) / 2.0
        cmx = np.bincount(eid, weights=mx) / cnt_e
        cmy = np.bincount(eid, weights=my) / cnt_e
        off = (mx - cmx[eid]) ** 2 + (my - cmy[eid]) ** 2
        order = np.lexsort((x_lo, y_lo, x_hi, y_hi, off, -pg.astype(np.int32), eid))
        first = np.ones(order.size, dtype=bool)
        first[1:] = eid[order][1:] != eid[order][:-1]
        k = order[first]
        return lo[k], hi[k], np.stack([x_lo[k], y_lo[k], x_hi[k], y_hi[k]], axis=1)

    strip = _strip_rows(w, block)
    edge_lo, edge_hi, portals = [], [], []
    for y0 in range(0, h, strip):
        found = edges_of_strip(y0, min(h, y0 + strip))
        if found is not None:
            edge_lo.append(found[0])
            edge_hi.append(found[1])
            portals.append(found[2])
    if not edge_lo:
        empty = np.zeros(0, dtype=np.int32)
        return empty, empty, np.zeros((0, 4), dtype=np.int32)
    return np.concatenate(edge_lo), np.concatenate(edge_hi), np.concatenate(portals)


def representatives(
    occ: np.ndarray, label: np.ndarray, n: int, block: int, gap_map: np.ndarray, rep_clearance: int
) -> np.ndarray:
    """rep[i] = the (x, y) int32 cell standing for node i: the most open cell of
    the component (``gap_map`` capped at ``rep_clearance``), then the nearest
    to the component's centroid, then smaller y, then smaller x."""
    h, w = occ.shape
    free = ~occ
    rep_xy = np.zeros((n, 2), dtype=np.int32)

    def reps_of_strip(y0: int, y1: int) -> None:
        fy, fx = np.nonzero(free[y0:y1])
        if fy.size == 0:
            return
        fy += y0
        fl = label[fy, fx]
        base = int(fl.min())
        fl -= base
        cnt = np.bincount(fl).astype(float)
        cx = np.bincount(fl, weights=fx) / np.maximum(cnt, 1)
        cy = np.bincount(fl, weights=fy) / np.maximum(cnt, 1)
        gap = np.minimum(gap_map[fy, fx], rep_clearance).astype(np.int32)
        d2 = (fx - cx[fl]) ** 2 + (fy - cy[fl]) ** 2
        order = np.lexsort((fx, fy, d2, -gap, fl))
        first = np.ones(order.size, dtype=bool)
        first[1:] = fl[order][1:] != fl[order][:-1]
        pick = order[first]
        rep_xy[fl[pick] + base, 0] = fx[pick]
        rep_xy[fl[pick] + base, 1] = fy[pick]

    strip = _strip_rows(w, block)
    for y0 in range(0, h, strip):
        reps_of_strip(y0, min(h, y0 + strip))
    return rep_xy


def chebyshev_gap(occ: np.ndarray, cap: int) -> np.ndarray:
    """Per cell: free cells between it and the nearest wall in Chebyshev distance
    (map edge = wall), capped at ``cap``; -1 on blocked cells. A lower bound of
    ``clearance_at`` (a Chebyshev gap >= r implies a Euclidean gap >= r).
    """
    h, w = occ.shape
    pad = np.ones((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = occ
    gap = np.full((h, w), cap, dtype=np.int8)  # cap <= 100 (CoarseGuide checks rep_clearance)
    gap[occ] = -1
    reached = pad
    for step in range(cap):
        grown = reached.copy()
        grown[1:, :] |= reached[:-1, :]
        grown[:-1, :] |= reached[1:, :]
        grown[:, 1:] |= grown[:, :-1].copy()
        grown[:, :-1] |= grown[:, 1:].copy()
        newly = grown[1:-1, 1:-1] & ~reached[1:-1, 1:-1]
        gap[newly] = step
        reached = grown
    return gap


def build(occ: np.ndarray, block: int, diagonal: str, rep_clearance: int) -> dict:
    """The abstraction of ``occ`` as the core reports it (``_core.BlockAbstraction``)."""
    occ = np.ascontiguousarray(occ, dtype=bool)
    label, n, rounds = label_components(occ, block, diagonal)
    gap = chebyshev_gap(occ, max(rep_clearance, 1))
    lo, hi, portal = abstract_edges(occ, label, n, block, diagonal, gap)
    rep = representatives(occ, label, n, block, gap, rep_clearance)
    cells = int(np.count_nonzero(~occ))
    return dict(
        label=label,
        n=n,
        rounds=rounds,
        gap=gap,
        lo=lo.astype(np.int32),
        hi=hi.astype(np.int32),
        portal=portal.astype(np.int32),
        rep=rep,
        cells_labelled=cells,
        build_operations=cells + int(lo.size),
    )
