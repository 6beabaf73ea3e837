"""odofuse._malloc: glibc's M_TOP_PAD, set by the CLI at start and never by the library."""

from __future__ import annotations

import ctypes
import json
import os
import platform
import subprocess
import sys
import textwrap

import pytest

from odofuse import _malloc

GLIBC = sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc"
needs_glibc = pytest.mark.skipif(not GLIBC, reason="M_TOP_PAD is a glibc malloc option")

# Run in a fresh interpreter: allocate and free 36 MiB of heap blocks, print how much free
# memory glibc keeps at the top of the heap (mallinfo2's keepcost), in MiB. With the
# default pad glibc trims the top down to its threshold (64 MiB at most); with a 256 MiB
# pad it keeps at least the pad.
_KEPT_MIB = textwrap.dedent("""
    def kept_mib():
        import ctypes

        class MallInfo2(ctypes.Structure):
            _fields_ = [(name, ctypes.c_size_t) for name in (
                "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
                "uordblks", "fordblks", "keepcost")]

        libc = ctypes.CDLL("libc.so.6")
        libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
        libc.free.argtypes = [ctypes.c_void_p]
        libc.mallinfo2.restype = MallInfo2
        blocks = [libc.malloc(96 * 1024) for _ in range(384)]  # under the mmap threshold
        for b in reversed(blocks):
            libc.free(b)
        return libc.mallinfo2().keepcost / 2**20
""")
PAD_KEPT_MIB = 128  # between glibc's largest trim threshold (64 MiB) and the 256 MiB pad


def _child(body: str) -> dict:
    """Run ``body`` (after the kept_mib() helper) in a new interpreter started without a
    pad in its environment; its last stdout line is JSON."""
    env = dict(os.environ)
    env.pop(_malloc.ENV_VAR, None)
    env.pop("GLIBC_TUNABLES", None)
    out = subprocess.run([sys.executable, "-c", _KEPT_MIB + textwrap.dedent(body)],
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@needs_glibc
def test_glibc_accepts_the_pad(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_malloc, "_applied", set())
    try:
        assert _malloc.keep_heap_pad(64) is True
        assert _malloc._applied == {64}
        assert _malloc.keep_heap_pad(64) is True  # once per value
    finally:
        _malloc.keep_heap_pad(_malloc.DEFAULT_TOP_PAD_MIB)


def test_no_libc_is_a_no_op(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_libc(*args: object, **kwargs: object) -> None:
        raise OSError("no libc here")

    monkeypatch.setattr(_malloc, "_applied", set())
    monkeypatch.setattr(ctypes, "CDLL", no_libc)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv(_malloc.ENV_VAR, raising=False)
    assert _malloc.keep_heap_pad(64) is False
    assert _malloc._applied == set()
    assert _malloc.keep_heap_pad_at_start(64) is False
    assert _malloc.ENV_VAR not in os.environ


def test_other_systems_are_left_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_malloc, "_applied", set())
    monkeypatch.setattr(sys, "platform", "darwin")
    monkeypatch.delenv(_malloc.ENV_VAR, raising=False)
    assert _malloc.keep_heap_pad(64) is False
    assert _malloc.keep_heap_pad_at_start(64) is False
    assert _malloc.ENV_VAR not in os.environ


def test_a_pad_the_user_set_is_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_malloc, "_applied", set())
    monkeypatch.setenv(_malloc.ENV_VAR, "131072")
    assert _malloc.keep_heap_pad_at_start(64) is False
    assert os.environ[_malloc.ENV_VAR] == "131072" and _malloc._applied == set()
    monkeypatch.delenv(_malloc.ENV_VAR)
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.malloc.top_pad=0")
    assert _malloc.keep_heap_pad_at_start(64) is False
    assert _malloc.ENV_VAR not in os.environ


@needs_glibc
def test_importing_the_library_leaves_the_allocator_alone() -> None:
    res = _child("""
        import json, os, sys
        import odofuse.sim, odofuse.data.loaders, odofuse.pipeline.app
        import odofuse.pipeline.steps, odofuse.sim.render
        print(json.dumps({"loaded": "odofuse._malloc" in sys.modules,
                          "env": "MALLOC_TOP_PAD_" in os.environ, "kept_mib": kept_mib()}))
    """)
    assert res["loaded"] is False and res["env"] is False
    assert res["kept_mib"] < PAD_KEPT_MIB


@needs_glibc
def test_cli_keeps_the_pad_in_itself_and_in_the_processes_it_starts(tmp_path) -> None:
    """``python -m odofuse`` (here ``--cfg job``, which starts no job) sets the pad in its
    own process and exports it; a joblib worker, as the synthetic renderer starts, keeps
    the same pad from glibc at its start."""
    res = _child(f"""
        import json, os, sys
        os.chdir({str(tmp_path)!r})
        sys.argv = ["odofuse", "--cfg", "job"]
        from odofuse.__main__ import main
        main()
        from joblib import Parallel, delayed
        worker = Parallel(n_jobs=2)(delayed(kept_mib)() for _ in range(2))
        print(json.dumps({{"env": os.environ.get("MALLOC_TOP_PAD_"), "kept_mib": kept_mib(),
                          "worker_kept_mib": worker}}))
    """)
    assert res["env"] == str(_malloc.HEAP_PAD_MIB * 2**20)
    assert res["kept_mib"] >= PAD_KEPT_MIB
    assert min(res["worker_kept_mib"]) >= PAD_KEPT_MIB
