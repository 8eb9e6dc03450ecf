"""Unit constants shared by the core and the file edges (pure)."""

from __future__ import annotations

import math

G_MPS2 = 9.80665  # standard gravity: m/s^2 per g
RAD_PER_DEG = math.pi / 180.0
