"""Chipmunk's segment query called once per beam from compiled code instead of from Python.

`PymunkRangefinder` asks Chipmunk's `cpSpaceSegmentQueryFirst` for every beam. Called through
cffi from a Python loop, the loop costs more than the query; here a numba kernel calls the same
C function through its address, so the readings are the same bits and only the loop is
compiled.

numba cannot pass C structs by value, and the function takes three: `cpVect start`, `cpVect
end` (two doubles each) and `cpShapeFilter` (a uintptr_t and two 32-bit masks, 16 bytes). The
kernel declares the signature the C compiler itself lowers these to, the "flattened" one:

    cpShape *f(cpSpace *, double sx, double sy, double ex, double ey, double radius,
               uint64 group, uint64 categories | mask << 32, cpSegmentQueryInfo *)

On the x86-64 System V ABI (Linux, macOS on Intel) a struct of two doubles is passed in two
SSE registers and a 16-byte struct of integers in two general registers, exactly as these
separate arguments are, so the flattened call is the same machine call. Elsewhere (Windows
passes such structs by reference; other CPUs were not tested) `available()` is False and
`PymunkRangefinder` keeps its cffi loop. The layout of every struct is checked against cffi's
before the first call.
"""

from __future__ import annotations

import platform
import sys

import numpy as np
import pymunk
from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from pymunk._chipmunk_cffi import ffi, lib

from symnav.tracks.infra.jit import kernel

# (struct, member) -> byte offset the flattened call and the kernel's reading assume.
_LAYOUT = {
    ("cpVect", "x"): 0,
    ("cpVect", "y"): 8,
    ("cpShapeFilter", "group"): 0,
    ("cpShapeFilter", "categories"): 8,
    ("cpShapeFilter", "mask"): 12,
    ("cpSegmentQueryInfo", "alpha"): 40,
}
_SIZES = {"cpFloat": 8, "cpVect": 16, "cpShapeFilter": 16, "cpSegmentQueryInfo": 48, "void *": 8}
INFO_DOUBLES = 6  # cpSegmentQueryInfo as float64s: shape, point (2), normal (2), alpha
ALPHA = 5  # the float64 of alpha in it


def available() -> bool:
    """Whether this platform's calling convention and pymunk's struct layouts are the ones the
    flattened call is written for (see the module's docstring)."""
    abi = sys.platform.startswith("linux") or sys.platform == "darwin"
    cpu = platform.machine().lower() in ("x86_64", "amd64")
    layout = all(ffi.sizeof(name) == size for name, size in _SIZES.items()) and all(
        ffi.offsetof(struct, member) == offset for (struct, member), offset in _LAYOUT.items()
    )
    return abi and cpu and layout


@intrinsic
def _segment_query_first(typingctx, fn, space, sx, sy, ex, ey, group, bits, info):
    """cpSpaceSegmentQueryFirst(space, (sx, sy), (ex, ey), 0, filter, info) through address fn;
    returns the shape hit (0 if none)."""
    u, f = types.uint64, types.float64
    sig = u(u, u, f, f, f, f, u, u, u)

    def codegen(context, builder, signature, args):
        i64, f64 = ir.IntType(64), ir.DoubleType()
        fnty = ir.FunctionType(i64, [i64, f64, f64, f64, f64, f64, i64, i64, i64])
        target = builder.inttoptr(args[0], fnty.as_pointer())
        radius = ir.Constant(f64, 0.0)
        return builder.call(target, [*args[1:6], radius, *args[6:]])

    return sig, codegen


@kernel(nogil=True)
def _measure(fn, space, group, bits, origins, ends, infos, max_range, out):
    """out[i, j] = alpha * max_range of beam j of car i, from origins[i] to ends[i, j]."""
    n_cars, n_beams = out.shape
    base = infos.ctypes.data
    for i in range(n_cars):
        sx, sy = origins[i, 0], origins[i, 1]
        for j in range(n_beams):
            k = i * n_beams + j
            address = base + k * (INFO_DOUBLES * 8)
            _segment_query_first(
                fn, space, sx, sy, ends[i, j, 0], ends[i, j, 1], group, bits, address
            )
            out[i, j] = infos[k * INFO_DOUBLES + ALPHA] * max_range


class CompiledQuery:
    """Every beam's `cpSpaceSegmentQueryFirst` in `space`, with `shape_filter`, in one compiled
    loop. Holds the space, so its address stays valid as long as this object lives; copies
    and pickles are built afresh on their own (copied) space."""

    def __init__(self, space: pymunk.Space, shape_filter: pymunk.ShapeFilter):
        if not available():
            raise RuntimeError("the compiled segment query needs x86-64 Linux or macOS")
        self.space = space
        self.shape_filter = shape_filter
        words = np.frombuffer(ffi.buffer(ffi.new("cpShapeFilter *", shape_filter)), np.uint64)
        self._group, self._bits = np.uint64(words[0]), np.uint64(words[1])
        self._fn = np.uint64(
            int(ffi.cast("uintptr_t", ffi.addressof(lib, "cpSpaceSegmentQueryFirst")))
        )
        self._space = np.uint64(int(ffi.cast("uintptr_t", space._space)))
        self._infos = np.zeros(0)

    def __reduce__(self) -> tuple:
        """A copy or an unpickled object takes its own space's address, never this one's."""
        return (CompiledQuery, (self.space, self.shape_filter))

    def measure(self, origins: np.ndarray, ends: np.ndarray, max_range: float) -> np.ndarray:
        """(N, B) readings [px]: alpha * max_range of each beam from `origins` (N, 2) to `ends`
        (N, B, 2), both C-contiguous float64 [px]."""
        n_cars, n_beams = ends.shape[:2]
        if origins.shape != (n_cars, 2) or ends.shape != (n_cars, n_beams, 2):
            raise ValueError(f"origins {origins.shape} and ends {ends.shape} do not match")
        for array in (origins, ends):
            if array.dtype != np.float64 or not array.flags.c_contiguous:
                raise ValueError("origins and ends must be C-contiguous float64 arrays")
        if self._infos.size < n_cars * n_beams * INFO_DOUBLES:
            self._infos = np.zeros(n_cars * n_beams * INFO_DOUBLES)
        out = np.empty((n_cars, n_beams))
        _measure(
            self._fn,
            self._space,
            self._group,
            self._bits,
            origins,
            ends,
            self._infos,
            float(max_range),
            out,
        )
        return out
