"""Strided views of a block buffer, seen as 1-D float arrays (the lockstep batch).

The lockstep kernel (:mod:`flexarm.sim._lockstep`) keeps each per-variant vector of a
block — the controller's state and parameters, the plant vector, the measurement, the
metric accumulators — as rows of one flat float buffer with the lane stride S (a
compile-time constant, :data:`flexarm.kernel.lanes.LANES`): slot m of a vector that starts
at row r0 is ``Z[(r0 + m)·S + l]`` for lane l. A *lane row* (:func:`lane_row`) is lane l's
view of that vector: ``v[m]`` reads and ``v[m] = a`` writes that slot, ``v[a:b]`` is the
view of slots a … b − 1, ``len(v)`` and ``v.shape`` are the vector's length. Code written
for arrays — the controller's step, the sensor, the metrics — runs on it unchanged (numba
compiles it for this type), and in a loop over lanes every access is to one buffer at
offsets that differ by constants, so LLVM proves the lanes independent and vectorises the
loop.

A *flat view* (:func:`flat_view`, stride 1) is ``buf[start:]`` without numpy's slicing:
the plant's, the loop's and the inner model's buffers of a block are flat views of one
allocation at constant offsets, which LLVM sees as one object at constant distances (a
lane loop over several separate arrays needs run-time alias checks, and past about a
hundred accesses LLVM gives up vectorising; a numpy slice clamps its start to the length,
which hides the distance).

Both are one type, :class:`StridedView`, a raw pointer and a length (no reference
counting): made inside compiled code from a live buffer, they never outlive it.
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

from .lanes import LANES


class StridedView(types.Type):
    """Slot m at ``ptr[m·stride]``: a lane row (stride LANES) or a flat view (stride 1)."""

    def __init__(self, stride: int):
        self.stride = stride
        super().__init__(name=f"StridedView({stride})")


lane_row_type = StridedView(LANES)
flat_view_type = StridedView(1)


@register_model(StridedView)
class _StridedViewModel(models.StructModel):
    def __init__(self, dmm, fe_type):
        members = [("ptr", types.CPointer(types.float64)), ("n", types.intp)]
        super().__init__(dmm, fe_type, members)


make_attribute_wrapper(StridedView, "n", "n")


def _is_buffer(t) -> bool:
    return isinstance(t, types.Array) and t.dtype == types.float64 and t.ndim == 1


def _slot_pointer(context, builder, base_type, base, index):
    """The address of slot ``index`` of ``base`` (a 1-D float array or a StridedView)."""
    if isinstance(base_type, StridedView):
        ptr = cgutils.create_struct_proxy(base_type)(context, builder, value=base).ptr
        index = builder.mul(index, ir.Constant(ir.IntType(64), base_type.stride))
    else:
        ptr = cgutils.create_struct_proxy(base_type)(context, builder, value=base).data
    return builder.gep(ptr, [index], inbounds=True)


def _view_intrinsic(result_type):
    @intrinsic
    def view(typingctx, base, start, n):
        """The view (``result_type``) of n slots whose slot 0 is slot ``start`` of base."""
        if not (_is_buffer(base) or isinstance(base, StridedView)):
            return None
        sig = result_type(base, types.intp, types.intp)

        def codegen(context, builder, signature, args):
            v = cgutils.create_struct_proxy(result_type)(context, builder)
            v.ptr = _slot_pointer(context, builder, signature.args[0], args[0], args[1])
            v.n = args[2]
            return v._getvalue()

        return sig, codegen

    return view


_lane_view = _view_intrinsic(lane_row_type)
_flat_view = _view_intrinsic(flat_view_type)


@intrinsic
def _load(typingctx, view, m):
    if not isinstance(view, StridedView):
        return None
    sig = types.float64(view, types.intp)

    def codegen(context, builder, signature, args):
        return builder.load(_slot_pointer(context, builder, signature.args[0], *args))

    return sig, codegen


@intrinsic
def _store(typingctx, view, m, x):
    if not isinstance(view, StridedView):
        return None
    sig = types.void(view, types.intp, types.float64)

    def codegen(context, builder, signature, args):
        builder.store(args[2], _slot_pointer(context, builder, signature.args[0], args[0],
                                             args[1]))
        return context.get_dummy_value()

    return sig, codegen


def lane_row(buf, r0, l, n):  # pragma: no cover - replaced in compiled code
    """Lane l's view of the n-slot vector at row r0 of block buffer ``buf`` (an array or a
    flat view)."""
    raise NotImplementedError("lane_row is for compiled code")


def flat_view(buf, start):  # pragma: no cover - replaced in compiled code
    """``buf[start:]`` of a 1-D float array as a flat view (see the module docstring)."""
    raise NotImplementedError("flat_view is for compiled code")


@overload(lane_row, inline="always")
def _ov_lane_row(buf, r0, l, n):
    def impl(buf, r0, l, n):
        return _lane_view(buf, r0 * LANES + l, n)
    return impl


@overload(flat_view, inline="always")
def _ov_flat_view(buf, start):
    if not _is_buffer(buf):
        return None

    def impl(buf, start):
        return _flat_view(buf, start, buf.shape[0] - start)
    return impl


@overload(operator.getitem)
def _ov_getitem(view, m):
    if not isinstance(view, StridedView):
        return None
    if isinstance(m, types.Integer):
        def impl(view, m):
            return _load(view, m)
        return impl
    if isinstance(m, types.SliceType) and view.stride == LANES:
        def impl(view, m):
            start = m.start if m.start >= 0 else 0
            stop = min(m.stop, view.n)
            return _lane_view(view, start, max(stop - start, 0))
        return impl
    return None


@overload(operator.setitem)
def _ov_setitem(view, m, x):
    if not isinstance(view, StridedView) or not isinstance(m, types.Integer):
        return None

    def impl(view, m, x):
        _store(view, m, float(x))
    return impl


@overload(len)
def _ov_len(view):
    if isinstance(view, StridedView):
        return lambda view: view.n
    return None


@overload_attribute(StridedView, "shape")
def _ov_shape(view):
    return lambda view: (view.n,)
