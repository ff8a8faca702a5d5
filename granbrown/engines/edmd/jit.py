"""How the event loop is compiled.

`event_kernel` is numba's njit without its reference-counting runtime (`_nrt=False`). Every
array passed into an njit function costs an atomic increment and decrement of its reference
count; with a dozen tables passed down at each event, that was a quarter of the run time
(measured with perf at φ = 0.1). The functions compiled this way allocate nothing (numba
refuses to compile an allocation without its runtime), so they need none; the callers that
allocate (schedule_all, the insertion) keep the ordinary njit.

The steps of an event (advance, crossing, collision, the cell-list moves, the pair scan and the
prediction) are compiled inline into the event loop (inline="always"): as calls, each passed
the descriptors of its tables on the stack (about 50 words a call, five or more calls a
collision). 3D, N = 4000: 1.10× collisions/s at φ = 0.1 for the small steps, then 1.04× and
1.09× at φ = 0.1 and 0.3 for the scan, 1.045× and 1.03× for the prediction (each against the
step before, two package copies alternated in one process, 2026-12-25); the first compile of
the loop takes about 60 s instead of 30 s.
"""
import numba as nb
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic


def event_kernel(**options):
    return nb.njit(cache=True, error_model="numpy", _nrt=False, **options)


@intrinsic
def prefetch_row(typingctx, table, row):
    """Ask the cache for row `row` of a 2D table ahead of its use (an x86 prefetcht0; results are
    unchanged). The event loop asks for the rows of the particle whose event is likely next while
    it handles the current one: a popped particle's rows were a cache miss at each event."""
    sig = types.void(table, row)

    def codegen(context, builder, signature, args):
        tablety = signature.args[0]
        array = context.make_array(tablety)(context, builder, args[0])
        pointer = cgutils.get_item_pointer2(context, builder, data=array.data,
                                            shape=cgutils.unpack_tuple(builder, array.shape),
                                            strides=cgutils.unpack_tuple(builder, array.strides),
                                            layout=tablety.layout, inds=[args[1], context.get_constant(types.intp, 0)],
                                            wraparound=False)
        i32, byte = ir.IntType(32), ir.IntType(8).as_pointer()
        pointer = builder.bitcast(pointer, byte)
        fetch = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [byte, i32, i32, i32]),
                                               "llvm.prefetch.p0")
        builder.call(fetch, [pointer, i32(0), i32(3), i32(1)])        # read, keep in all levels, data
        return context.get_dummy_value()
    return sig, codegen
