"""Keep the C heap's large blocks in the process, for nodes that pass camera frames around.

A 1280 x 720 frame is 2.7 MB of image and 14.7 MB of cloud, and every frame makes a few
buffers of that size on each side of the wire (the serialized message, the socket's read
buffer, the message's data). glibc serves a block this large with a fresh mmap and returns it
to the kernel when freed, so each new buffer pays a page fault per 4 KiB page, 3,600 for a
cloud, slow on a virtual machine. With the blocks kept in the heap (the mmap threshold above the
cloud's size, no trimming), the next frame reuses the pages of the last one: on the 2-core VM
this cut the vision node's wait for a frame from ~95 to ~70 ms (vision_bench, 4 x 15 scenes
each way, interleaved). The price: the heap keeps its peak size, a few frames' worth.

The same as starting the process with MALLOC_MMAP_THRESHOLD_ and MALLOC_TRIM_THRESHOLD_ set.
"""
from __future__ import annotations

import ctypes
import ctypes.util

# mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
#: Blocks up to this size come from the heap (glibc caps the threshold at 32 MiB on 64 bits).
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
#: The heap gives memory back only when this much is free at its top.
TRIM_THRESHOLD_BYTES = 1024 * 1024 * 1024


def keep_large_buffers() -> bool:
    """Tune glibc's malloc as described above; False where the C library is not glibc (nothing
    changed then)."""
    name = ctypes.util.find_library("c")
    if not name:
        return False
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    ok = mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1
    return mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) == 1 and ok
