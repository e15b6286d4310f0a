"""A team of numba threads inside one parallel loop: atomics, a barrier and a gate.

A parallel loop (``numba.prange``) costs a fork and a join, 1-5 us on two threads on the
machines measured (docs/performance.md), more than a FIRE step's work per thread at
N ~ 10^3.  FIRE's parallel engine (``fire.fire_loop``) therefore enters one parallel loop
per minimisation, of ``numba.get_num_threads()`` members, one per thread, and the members
keep step with a spinning barrier, about 0.25 us.  A barrier needs every member running at
once; ``gate`` checks that they are before any of them starts, so that a loop whose
iterations were not spread one per thread is called off (and run on one thread) rather
than left waiting for ever.

The state lives in an int64 array ``sync`` of ``SYNC`` entries, zero before the loop.
"""
from __future__ import annotations

import numba as nb
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from llvmlite import ir

COUNT, GENERATION, ARRIVED, VERDICT = range(4)     # the entries of ``sync``
SYNC = 4
GO, CALLED_OFF = 1, 2                               # the gate's verdicts
YIELD_SPINS = 1 << 12          # spins (a few us) before a waiting member yields its core
GATE_SPINS = YIELD_SPINS + 100_000                  # then about 0.1-0.3 s of yields


def _pointer(context, builder, arrty, arr, idx):
    ary = context.make_array(arrty)(context, builder, arr)
    return cgutils.get_item_pointer(context, builder, arrty, ary, [idx])


@intrinsic
def fetch_add(typingctx, arr, idx, val):
    """a[i] += val, atomically (sequentially consistent); returns the old a[i] (int64)."""
    def codegen(context, builder, sig, args):
        ptr = _pointer(context, builder, sig.args[0], args[0], args[1])
        return builder.atomic_rmw("add", ptr, args[2], "seq_cst")
    return types.int64(arr, idx, types.int64), codegen


@intrinsic
def load(typingctx, arr, idx):
    """a[i], read atomically (sequentially consistent) (int64)."""
    def codegen(context, builder, sig, args):
        ptr = _pointer(context, builder, sig.args[0], args[0], args[1])
        return builder.load_atomic(ptr, "seq_cst", 8)
    return types.int64(arr, idx), codegen


@intrinsic
def compare_exchange(typingctx, arr, idx, old, new):
    """a[i] = new if a[i] == old, atomically; returns the a[i] found (int64)."""
    def codegen(context, builder, sig, args):
        ptr = _pointer(context, builder, sig.args[0], args[0], args[1])
        pair = builder.cmpxchg(ptr, args[2], args[3], "seq_cst", "seq_cst")
        return builder.extract_value(pair, 0)
    return types.int64(arr, idx, types.int64, types.int64), codegen


@intrinsic
def sched_yield(typingctx):
    """Let another thread run on this core (POSIX ``sched_yield``)."""
    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(32), []),
                                            "sched_yield")
        builder.call(fn, [])
        return context.get_dummy_value()
    return types.void(), codegen


@nb.njit(cache=True, inline="always")
def wait(spins):
    """One more spin of a waiting member: after ``YIELD_SPINS`` it yields its core at
    each spin, so that on a busy machine the member it waits for gets to run."""
    if spins > YIELD_SPINS:
        sched_yield()
    return spins + 1


@nb.njit(cache=True, inline="always")
def barrier(sync, T):
    """Wait until all T members have arrived (a sense-reversing counter barrier).

    What a member wrote before it is seen by every member after it: the counter's
    atomic operations are sequentially consistent, so neither the compiler nor the
    processor moves a load or a store across them.
    """
    if T == 1:
        return
    generation = load(sync, GENERATION)
    if fetch_add(sync, COUNT, 1) == T - 1:
        fetch_add(sync, COUNT, -T)
        fetch_add(sync, GENERATION, 1)
    else:
        spins = 0
        while load(sync, GENERATION) == generation:
            spins = wait(spins)


@nb.njit(cache=True, inline="always")
def gate(sync, T):
    """True if all T members of the loop are running at once; each member calls it first.

    The last member to arrive says GO.  A member that has waited ``GATE_SPINS`` spins
    (about 0.1-0.3 s) for the others calls the loop off instead (they are queued behind it on its thread);
    the first verdict stands, so either every member runs or none does.
    """
    if fetch_add(sync, ARRIVED, 1) == T - 1:
        compare_exchange(sync, VERDICT, 0, GO)
    else:
        spins = 0
        while load(sync, VERDICT) == 0:
            spins = wait(spins)
            if spins > GATE_SPINS:
                compare_exchange(sync, VERDICT, 0, CALLED_OFF)
    return load(sync, VERDICT) == GO
