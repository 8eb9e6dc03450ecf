"""The calibration record's format name and version (docs/calibration-record.md).

Apart from hilstation.calib.record so that code which only reads or checks a record file (push, export)
does not load the numerics.
"""

RECORD_FORMAT = "hilstation.calibration"
RECORD_VERSION = 1
