"""large_buffers: glibc's malloc keeps large blocks in the heap once tuned."""
from __future__ import annotations

import subprocess
import sys

from ur5_block_sorter.ros import large_buffers

# What rospy does with a 15 MB message: a connection thread reads it in 1 MB pieces into a
# BytesIO, copies the message out and empties the buffer. Counted: the page faults of five
# such frames after a first one, each in a new thread (a lazy subscriber's connections are new).
_PROBE = r"""
import io, resource, sys, threading
from ur5_block_sorter.ros.large_buffers import keep_large_buffers
if sys.argv[1] == "tuned":
    assert keep_large_buffers()
def frame():
    b = io.BytesIO()
    for _ in range(15):
        b.write(bytes(1_000_000))
    data = b.getvalue()[:]
    b.truncate(0)
    del data
def in_a_thread():
    t = threading.Thread(target=frame)
    t.start()
    t.join()
in_a_thread()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(5):
    in_a_thread()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _page_faults(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", _PROBE, mode], capture_output=True, text=True, check=True)
    return int(out.stdout.strip())


def test_tuning_says_it_applied_on_glibc():
    assert large_buffers.keep_large_buffers() is True


def test_tuned_process_reuses_the_pages_of_freed_frames():
    # Measured here: ~26,000 faults untuned (a fresh 20 MB a frame), ~4,000 tuned.
    tuned, default = _page_faults("tuned"), _page_faults("default")
    assert tuned * 3 < default, (tuned, default)
    assert tuned < 5 * 1500
