"""odofuse._malloc: glibc's M_TOP_PAD, and a quiet no-op without glibc."""

from __future__ import annotations

import ctypes
import platform
import sys

import pytest

from odofuse import _malloc


@pytest.mark.skipif(not sys.platform.startswith("linux") or platform.libc_ver()[0] != "glibc",
                    reason="M_TOP_PAD is a glibc malloc option")
def test_glibc_accepts_the_pad(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_malloc, "_applied", set())
    assert _malloc.keep_heap_pad(64) is True
    assert _malloc._applied == {64}
    assert _malloc.keep_heap_pad(64) is True  # once per value


def test_no_libc_is_a_no_op(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_libc(*args: object, **kwargs: object) -> None:
        raise OSError("no libc here")

    monkeypatch.setattr(_malloc, "_applied", set())
    monkeypatch.setattr(ctypes, "CDLL", no_libc)
    monkeypatch.setattr(sys, "platform", "linux")
    assert _malloc.keep_heap_pad(64) is False
    assert _malloc._applied == set()


def test_other_systems_are_left_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_malloc, "_applied", set())
    monkeypatch.setattr(sys, "platform", "darwin")
    assert _malloc.keep_heap_pad(64) is False
