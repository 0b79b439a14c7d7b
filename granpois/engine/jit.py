"""The decorator of the engine's hot kernels.

`kernel` is numba's njit with the on-disk cache and without the NRT (numba's reference-counting
runtime). The hot kernels only read and write arrays the caller owns; they never allocate. With the
NRT on, numba still emits atomic reference-count updates for array arguments around calls and raise
paths, a large part of a prediction's cost (docs/engine.md). A kernel that allocates
does not compile under `kernel` (numba refuses), so the rule enforces itself; allocating helpers
(renumbering, calendar build) keep plain `njit(cache=True)`.

Division follows IEEE 754 (numba's "numpy" error model): x / 0 is inf or nan, not a raised
ZeroDivisionError. Kernels report errors by status code, never by exception, and the branchless
roots (roots.pair_time) compute quotients they then discard.

`inlined` is `kernel` inlined into its caller by numba itself: for the pair scan, the axis events,
the calendar's fast paths and the event handlers, which take many array arguments.

`prefetch(a, i)` asks the CPU to start loading row i of array a into the cache and returns at once
(LLVM's llvm.prefetch; it never faults and changes no result). Beyond the L2 cache an event waits
on a chain of dependent loads; prefetching what the next event and the calendar will read, while
this event computes, hides part of that (loop.py, calendar.py).
"""

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

kernel = njit(cache=True, _nrt=False, error_model="numpy")
inlined = njit(cache=True, _nrt=False, error_model="numpy", inline="always")


@intrinsic
def prefetch(typingctx, array, row):
    """Hint: load row `row` of `array` (1D: the element) into the cache, for reading, keep it close."""

    def codegen(context, builder, signature, args):
        aryty, rowty = signature.args
        ary = context.make_array(aryty)(context, builder, args[0])
        zero = context.get_constant(types.intp, 0)
        index = [context.cast(builder, args[1], rowty, types.intp)] + [zero] * (aryty.ndim - 1)
        address = cgutils.get_item_pointer(context, builder, aryty, ary, index, wraparound=False)
        i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                            "llvm.prefetch.p0")
        read, locality_high, data = ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)
        builder.call(fn, [builder.bitcast(address, i8p), read, locality_high, data])
        return context.get_dummy_value()

    return types.void(array, row), codegen


def _stack_array(dtype, lltype):
    """An intrinsic making a 1D `dtype` array of `size` (a literal) elements on the stack of the
    function it is inlined into: scratch space for a kernel, which may not allocate. Its contents
    start undefined; it lives as long as that function's frame (the space is reserved in its entry
    block)."""

    def stack_array(typingctx, size):
        if not isinstance(size, types.IntegerLiteral):
            return None
        n = size.literal_value
        arrayty = types.Array(dtype, 1, "C")

        def codegen(context, builder, signature, args):
            data = cgutils.alloca_once(builder, lltype, size=n)
            ary = context.make_array(arrayty)(context, builder)
            intp = lambda v: context.get_constant(types.intp, v)  # noqa: E731
            context.populate_array(ary, data=data, shape=cgutils.pack_array(builder, [intp(n)]),
                                   strides=cgutils.pack_array(builder, [intp(8)]), itemsize=intp(8), meminfo=None)
            return ary._getvalue()

        return arrayty(size), codegen

    return intrinsic(stack_array)


stack_ints = _stack_array(types.int64, ir.IntType(64))
stack_floats = _stack_array(types.float64, ir.DoubleType())
