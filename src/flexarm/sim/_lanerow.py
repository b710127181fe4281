"""One lane's column of a block buffer, seen as a 1-D float array (the lockstep batch).

The lockstep kernel (:mod:`flexarm.sim._lockstep`) keeps each per-variant vector of a
block — the controller's state and parameters, the plant vector, the measurement, the
metric accumulators — as rows of one flat float buffer with the lane stride S (a
compile-time constant, :data:`flexarm.sim._advance.LANES`): slot m of a vector that starts
at row r0 is ``Z[(r0 + m)·S + l]`` for lane l. A :class:`LaneRow` is lane l's view of that
vector: ``v[m]`` reads and ``v[m] = a`` writes that slot, ``v[a:b]`` is the view of slots
a … b − 1, ``len(v)`` and ``v.shape`` are the vector's length. Code written for arrays —
the controller's step, the sensor, the metrics — runs on it unchanged (numba compiles it
for this type), and in a loop over lanes every access is to one buffer at offsets that
differ by constants, so LLVM proves the lanes independent and vectorises the loop.

It holds a raw pointer to the buffer (no reference counting); it is made inside compiled
code from a live buffer and never outlives it.
"""

from __future__ import annotations

import operator

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import (
    intrinsic,
    make_attribute_wrapper,
    models,
    overload,
    overload_attribute,
    register_model,
)

from ._advance import LANES


class LaneRowType(types.Type):
    def __init__(self):
        super().__init__(name="LaneRow")


lane_row_type = LaneRowType()


@register_model(LaneRowType)
class _LaneRowModel(models.StructModel):
    def __init__(self, dmm, fe_type):
        members = [("ptr", types.CPointer(types.float64)), ("n", types.intp)]
        super().__init__(dmm, fe_type, members)


make_attribute_wrapper(LaneRowType, "ptr", "ptr")
make_attribute_wrapper(LaneRowType, "n", "n")


@intrinsic
def _row_at(typingctx, buf, start, n):
    """The LaneRow of ``n`` slots whose slot 0 is ``buf[start]`` (stride LANES)."""
    if not (isinstance(buf, types.Array) and buf.dtype == types.float64 and buf.ndim == 1):
        return None
    sig = lane_row_type(buf, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        arr = cgutils.create_struct_proxy(signature.args[0])(context, builder, value=args[0])
        row = cgutils.create_struct_proxy(signature.return_type)(context, builder)
        row.ptr = builder.gep(arr.data, [args[1]], inbounds=True)
        row.n = args[2]
        return row._getvalue()

    return sig, codegen


@intrinsic
def _shift(typingctx, row, start, n):
    """The LaneRow of ``n`` slots from slot ``start`` of ``row``."""
    if not isinstance(row, LaneRowType):
        return None
    sig = lane_row_type(row, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        src = cgutils.create_struct_proxy(lane_row_type)(context, builder, value=args[0])
        off = builder.mul(args[1], ir.Constant(ir.IntType(64), LANES))
        out = cgutils.create_struct_proxy(lane_row_type)(context, builder)
        out.ptr = builder.gep(src.ptr, [off], inbounds=True)
        out.n = args[2]
        return out._getvalue()

    return sig, codegen


@intrinsic
def _load(typingctx, row, m):
    if not isinstance(row, LaneRowType):
        return None
    sig = types.float64(row, types.intp)

    def codegen(context, builder, signature, args):
        src = cgutils.create_struct_proxy(lane_row_type)(context, builder, value=args[0])
        off = builder.mul(args[1], ir.Constant(ir.IntType(64), LANES))
        return builder.load(builder.gep(src.ptr, [off], inbounds=True))

    return sig, codegen


@intrinsic
def _store(typingctx, row, m, v):
    if not isinstance(row, LaneRowType):
        return None
    sig = types.void(row, types.intp, types.float64)

    def codegen(context, builder, signature, args):
        src = cgutils.create_struct_proxy(lane_row_type)(context, builder, value=args[0])
        off = builder.mul(args[1], ir.Constant(ir.IntType(64), LANES))
        builder.store(args[2], builder.gep(src.ptr, [off], inbounds=True))
        return context.get_dummy_value()

    return sig, codegen


@overload(operator.getitem)
def _ov_getitem(row, m):
    if not isinstance(row, LaneRowType):
        return None
    if isinstance(m, types.Integer):
        def impl(row, m):
            return _load(row, m)
        return impl
    if isinstance(m, types.SliceType):
        def impl(row, m):
            start = m.start if m.start >= 0 else 0
            stop = min(m.stop, row.n)
            return _shift(row, start, max(stop - start, 0))
        return impl
    return None


@overload(operator.setitem)
def _ov_setitem(row, m, v):
    if not isinstance(row, LaneRowType) or not isinstance(m, types.Integer):
        return None

    def impl(row, m, v):
        _store(row, m, float(v))
    return impl


@overload(len)
def _ov_len(row):
    if isinstance(row, LaneRowType):
        return lambda row: row.n
    return None


@overload_attribute(LaneRowType, "shape")
def _ov_shape(row):
    return lambda row: (row.n,)


# ---- a block's buffers as flat views of one allocation
class FlatViewType(types.Type):
    def __init__(self):
        super().__init__(name="FlatView")


flat_view_type = FlatViewType()


@register_model(FlatViewType)
class _FlatViewModel(models.StructModel):
    def __init__(self, dmm, fe_type):
        members = [("ptr", types.CPointer(types.float64))]
        super().__init__(dmm, fe_type, members)


@intrinsic
def flat_view(typingctx, buf, start):
    """``buf[start:]`` as a raw flat view (``v[m]`` is ``buf[start + m]``). Views of one
    buffer at constant offsets are, for LLVM, one object at constant distances: a lane loop
    over several of them needs no run-time alias checks (separate arrays would, and past
    about a hundred accesses LLVM gives up vectorising; numpy slices clamp their start to
    the length, which hides the distance)."""
    if not (isinstance(buf, types.Array) and buf.dtype == types.float64 and buf.ndim == 1):
        return None
    sig = flat_view_type(buf, types.intp)

    def codegen(context, builder, signature, args):
        arr = cgutils.create_struct_proxy(signature.args[0])(context, builder, value=args[0])
        v = cgutils.create_struct_proxy(flat_view_type)(context, builder)
        v.ptr = builder.gep(arr.data, [args[1]], inbounds=True)
        return v._getvalue()

    return sig, codegen


@intrinsic
def _flat_row_at(typingctx, view, start, n):
    if not isinstance(view, FlatViewType):
        return None
    sig = lane_row_type(view, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        v = cgutils.create_struct_proxy(flat_view_type)(context, builder, value=args[0])
        row = cgutils.create_struct_proxy(lane_row_type)(context, builder)
        row.ptr = builder.gep(v.ptr, [args[1]], inbounds=True)
        row.n = args[2]
        return row._getvalue()

    return sig, codegen


@intrinsic
def _flat_load(typingctx, view, m):
    if not isinstance(view, FlatViewType):
        return None
    sig = types.float64(view, types.intp)

    def codegen(context, builder, signature, args):
        v = cgutils.create_struct_proxy(flat_view_type)(context, builder, value=args[0])
        return builder.load(builder.gep(v.ptr, [args[1]], inbounds=True))

    return sig, codegen


@intrinsic
def _flat_store(typingctx, view, m, x):
    if not isinstance(view, FlatViewType):
        return None
    sig = types.void(view, types.intp, types.float64)

    def codegen(context, builder, signature, args):
        v = cgutils.create_struct_proxy(flat_view_type)(context, builder, value=args[0])
        builder.store(args[2], builder.gep(v.ptr, [args[1]], inbounds=True))
        return context.get_dummy_value()

    return sig, codegen


@overload(operator.getitem)
def _ov_flat_getitem(v, m):
    if isinstance(v, FlatViewType) and isinstance(m, types.Integer):
        return lambda v, m: _flat_load(v, m)
    return None


@overload(operator.setitem)
def _ov_flat_setitem(v, m, x):
    if isinstance(v, FlatViewType) and isinstance(m, types.Integer):
        def impl(v, m, x):
            _flat_store(v, m, float(x))
        return impl
    return None


def lane_row(buf, r0, l, n):  # pragma: no cover - replaced in compiled code
    """Lane l's view of the n-slot vector at row r0 of block buffer ``buf``."""
    raise NotImplementedError("lane_row is for compiled code")


@overload(lane_row, inline="always")
def _ov_lane_row(buf, r0, l, n):
    if isinstance(buf, FlatViewType):
        def impl(buf, r0, l, n):
            return _flat_row_at(buf, r0 * LANES + l, n)
    else:
        def impl(buf, r0, l, n):
            return _row_at(buf, r0 * LANES + l, n)
    return impl


