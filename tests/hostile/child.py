"""Run one calibkit command line in a fresh process in which file permissions hold.

``python child.py '["argv", ...]' TIMEOUT_S``: the CPU time is limited to TIMEOUT_S
(RLIMIT_CPU: the kernel sends SIGXCPU), and a root process first drops its
override capabilities (root may write into read-only folders). Started with
fork + exec by :func:`hostile.harness.run_unprivileged`: forking the test worker itself
is not safe, it has threads (OpenCV's pool, BLAS, execnet's reader), and a child that
inherits a lock one of them held hangs without using any CPU.
"""

from __future__ import annotations

import ctypes
import json
import os
import resource
import sys


def drop_file_capabilities() -> None:
    """Drop CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH from this (root) process, so that
    file permissions apply to it as to any user."""

    class Header(ctypes.Structure):
        _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]

    class Data(ctypes.Structure):
        _fields_ = [
            ("effective", ctypes.c_uint32),
            ("permitted", ctypes.c_uint32),
            ("inheritable", ctypes.c_uint32),
        ]

    libc = ctypes.CDLL(None, use_errno=True)
    hdr, data = Header(0x20080522, 0), (Data * 2)()  # _LINUX_CAPABILITY_VERSION_3
    if libc.capget(ctypes.byref(hdr), data) != 0:
        raise OSError(ctypes.get_errno(), "capget")
    keep = ~((1 << 1) | (1 << 2)) & 0xFFFFFFFF
    for fld in ("effective", "permitted", "inheritable"):
        setattr(data[0], fld, getattr(data[0], fld) & keep)
    if libc.capset(ctypes.byref(hdr), data) != 0:
        raise OSError(ctypes.get_errno(), "capset")


def main() -> int:
    argv, timeout_s = json.loads(sys.argv[1]), int(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_CPU, (timeout_s, timeout_s + 1))
    if os.geteuid() == 0:
        drop_file_capabilities()
    from calibkit.cli.main import main as calibkit

    return calibkit(list(argv))


if __name__ == "__main__":
    sys.exit(main())
