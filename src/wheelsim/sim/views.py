"""Cheap views for kernels: a vector or matrix view of part of a flat per-run array.

A block kernel receives its state and parameters as flat (S,) and (P,) arrays
(:mod:`wheelsim.sim.protocols`) and most of its equations are written on small matrices.
``flat[a:b]`` and ``flat[a:b].reshape((r, c))`` give the views, but in numba each costs about
20 ns (slice normalisation, reference counting, and for ``reshape`` a call into its C runtime),
which a kernel ticking every plant step pays several times a step: measured, the seed 000
observer's kernel took 300 ns a tick with them and 50 ns with these. :func:`vector_view` and
:func:`matrix_view` build the same C-contiguous views inline: data pointer ``flat.data + start``,
shape (size,) or (rows, cols), sharing ``flat``'s memory.

They are BORROWED views: no reference count, no bounds check. Use them only inside a kernel,
on an array that outlives the call (the kernel's own arguments), never return or store them,
and keep ``start + size <= flat.shape[0]`` (the kernels derive these numbers from their layout).
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.core.imputils import impl_ret_untracked
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

__all__ = ["matrix_view", "vector_view"]


@intrinsic
def matrix_view(typingctx, flat, start, rows, cols):
    """``flat[start:start + rows * cols].reshape((rows, cols))`` without its overhead (module docstring: a borrowed view)."""
    if not (isinstance(flat, types.Array) and flat.ndim == 1 and flat.layout == "C"):
        return None
    ret = types.Array(flat.dtype, 2, "C")
    sig = ret(flat, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        src = make_array(signature.args[0])(context, builder, args[0])
        start_v, rows_v, cols_v = args[1], args[2], args[3]
        out = make_array(ret)(context, builder)
        itemsize = context.get_constant(types.intp, context.get_abi_sizeof(context.get_data_type(flat.dtype)))
        populate_array(
            out,
            data=builder.gep(src.data, [start_v]),
            shape=cgutils.pack_array(builder, [rows_v, cols_v]),
            strides=cgutils.pack_array(builder, [builder.mul(cols_v, itemsize), itemsize]),
            itemsize=itemsize,
            meminfo=None,
        )
        return impl_ret_untracked(context, builder, ret, out._getvalue())

    return sig, codegen


@intrinsic
def vector_view(typingctx, flat, start, size):
    """``flat[start:start + size]`` without slice overhead (module docstring: a borrowed view)."""
    if not (isinstance(flat, types.Array) and flat.ndim == 1 and flat.layout == "C"):
        return None
    ret = types.Array(flat.dtype, 1, "C")
    sig = ret(flat, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        src = make_array(signature.args[0])(context, builder, args[0])
        out = make_array(ret)(context, builder)
        itemsize = context.get_constant(types.intp, context.get_abi_sizeof(context.get_data_type(flat.dtype)))
        populate_array(
            out,
            data=builder.gep(src.data, [args[1]]),
            shape=cgutils.pack_array(builder, [args[2]]),
            strides=cgutils.pack_array(builder, [itemsize]),
            itemsize=itemsize,
            meminfo=None,
        )
        return impl_ret_untracked(context, builder, ret, out._getvalue())

    return sig, codegen
