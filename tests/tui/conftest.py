"""The TUI tests use the C firmware's host build too (the bench session runs against both boards)."""

from __future__ import annotations

from tests.fw.device import fw_host_binary

__all__ = ["fw_host_binary"]
