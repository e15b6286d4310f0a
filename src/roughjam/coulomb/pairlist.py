"""The Coulomb model's pair list, compiled: sorted by pair key, carrying xi through rebuilds.

The list (``neighbours``' cell lists and pair table) is kept sorted by the key i N + j
(i, j oriented by ``rank``), and ``xi[k]`` belongs to its pair k.  A rebuild saves the
pairs with xi != 0 (sorted keys), builds and sorts the new list and merges the two: the
state survives rebuilds and box rescalings exactly.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ..neighbours import _fill_pairs, pair_directions, wrap


@nb.njit(cache=True)
def save_state(pairs, xi, npairs, N, keys, saved):
    """Copy the pairs with xi != 0 into (``keys``, ``saved``), key = i N + j; return the count.

    The list is sorted by key, so the copy is too."""
    m = 0
    for k in range(npairs):
        if xi[k] != 0.0:
            keys[m] = pairs[k, 0] * N + pairs[k, 1]
            saved[m] = xi[k]
            m += 1
    return m


@nb.njit(cache=True)
def restore_state(pairs, npairs, N, xi, keys, saved, n_saved):
    """xi[k] = the saved value of pair k's key, or 0 (a merge of two sorted lists)."""
    m = 0
    for k in range(npairs):
        key = pairs[k, 0] * N + pairs[k, 1]
        while m < n_saved and keys[m] < key:
            m += 1
        xi[k] = saved[m] if (m < n_saved and keys[m] == key) else 0.0


@nb.njit(cache=True)
def build_sorted(pos, rad, L, skin, pairs, table, ref, rank):
    """Wrap ``pos``, list the pairs with r < R_i + R_j + skin (``neighbours``' cell lists),
    orient them by ``rank``, sort them by key i N + j and fill their table columns
    (image, R_i + R_j); copy ``pos`` into ``ref``.  Returns the count (> len(pairs): full)."""
    wrap(pos, L)
    ref[:, :] = pos
    count = _fill_pairs(pos, rad, L, 1.0, skin, pairs)
    if count > pairs.shape[0]:
        return count
    N = pos.shape[0]
    keys = np.empty(count, dtype=np.int64)
    for k in range(count):
        i, j = pairs[k, 0], pairs[k, 1]
        if rank[i] > rank[j]:
            i, j = j, i
        keys[k] = i * N + j
    order = np.argsort(keys)
    for k in range(count):
        key = keys[order[k]]
        pairs[k, 0] = key // N
        pairs[k, 1] = key % N
    pair_directions(pos, rad, L, pairs, count, table, rank, False)
    return count


@nb.njit(cache=True)
def rebuild(pos, rad, L, skin, pairs, table, ref, rank, xi, npairs, keys, saved):
    """Save the state, rebuild the list, restore the state: (count, number saved)."""
    n_saved = save_state(pairs, xi, npairs, pos.shape[0], keys, saved)
    count = build_sorted(pos, rad, L, skin, pairs, table, ref, rank)
    if count <= pairs.shape[0]:
        restore_state(pairs, count, pos.shape[0], xi, keys, saved, n_saved)
    return count, n_saved
