"""The bytes of one sample message record as a capture writes it (opcode, length, message head, the layout's
payload): every one the same length, which is what lets the reader find them in runs and copy them in bulk."""

from __future__ import annotations

from typing import Final

import numpy as np

from hilstation.log import layout
from hilstation.log.mcap_format import MESSAGE_HEAD, RECORD_HEAD

SAMPLE_RECORD_LEN: Final = MESSAGE_HEAD.size + layout.SAMPLE_BYTES  # a sample record's body
SAMPLE_RECORD_STEP: Final = RECORD_HEAD.size + SAMPLE_RECORD_LEN  # one whole sample record: opcode, length, body
PAYLOAD_AT: Final = RECORD_HEAD.size + MESSAGE_HEAD.size  # where the payload starts in a sample record
PREFIX_BYTES: Final = RECORD_HEAD.size + 2  # opcode, length and channel id: the same bytes in every sample record
PREFIX_VOID: Final = np.dtype((np.void, PREFIX_BYTES))
PAYLOAD_VOID: Final = np.dtype((np.void, layout.SAMPLE_BYTES))
