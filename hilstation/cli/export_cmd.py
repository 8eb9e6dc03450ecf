"""`hilstation export`: a calibration record's parameters for a firmware build or another tool.

  hilstation export calibration/<uid>.json --format c-header -o hs_defaults.h
  make -C firmware_proto fw-host FW_DEFAULTS=$PWD/hs_defaults.h     the firmware core with these defaults
  hilstation export calibration/<uid>.json --format json -o params.json
  hilstation export calibration/<uid>.json --format toml             to stdout

Formats: c-header (HS_DEFAULT_<NAME>_BITS macros that the firmware core compiles in), json, toml. The output
is deterministic: the same record gives the same bytes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hilstation.cli.outputs import STDOUT, is_stdout, write_text
from hilstation.export.formats import RENDER, ExportFormat, export_set
from hilstation.records import read_record


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("record", type=Path, help="calibration record (calibration/<uid>.json)")
    parser.add_argument("--format", required=True, choices=[f.value for f in ExportFormat], help="output format")
    parser.add_argument("-o", "--output", type=Path, help="output file, or - for stdout [stdout]")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    record = read_record(args.record)
    text = RENDER[ExportFormat(args.format)](export_set(record, source=args.record.name))
    output: Path = args.output or Path(STDOUT)
    write_text(output, text)
    if not is_stdout(output):
        print(f"{args.format} written to {output}", file=sys.stderr)
    return 0
