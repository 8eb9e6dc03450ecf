"""The C fuzzing (firmware_proto/fuzz/) and its two oracles beyond "no crash".

(a) The C decoder (the firmware's: hs_decoder_push one byte at a time, then hs_msg_decode; printed as JSON by
    firmware_proto/tests/decode_dump.c) and hilstation.protocol's Python decoder agree on every input: the same
    frames, refusals and messages, in the same order, and the same counters. On the committed corpus (as is, and
    with every frame's CRC made right, so the payloads reach both decoders) and on hypothesis' streams.
(b) Feeding bytes one at a time gives what feeding them at once gives: in Python here (feed, feed_blocks and
    random splits); in C inside the libFuzzer targets (fuzz_frame: the stream against each piece judged whole;
    fuzz_fw_rx: hs_fw_rx per byte against per frame).

The libFuzzer targets run a bounded smoke here (FUZZ_RUNS inputs each, as nanopb's CI does); `make -C
firmware_proto fuzz FUZZ_SECONDS=600` is the long run (docs/firmware.md).
"""

from __future__ import annotations

import itertools
import json
import math
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hilstation.protocol import MESSAGE_CLASSES, MessageDecoder, Received, cobs, encode_message
from hilstation.protocol.crc import crc32
from hilstation.protocol.frame import FrameError, Header, encode_frame_fields
from hilstation.protocol.messages import CRC_SIZE, HEADER_SIZE, MAX_PAYLOAD, FrameFlag, Message, MsgType, Sample
from hilstation.protocol.stream import each_received
from tests.conftest import PROTO, SUMMARY
from tests.protocol.strategies import any_message
from tests.test_c_codec import make  # the C build, as the codec tests run it

CORPUS = PROTO / "fuzz" / "corpus"
FUZZ_RUNS = 2000
TARGETS = ("fuzz_frame", "fuzz_fw_rx")
STAT_NAMES = ("frames_ok", "framing", "crc", "oversize", "bad_version", "unknown_type", "malformed")


@pytest.fixture(scope="module")
def dump(tmp_path_factory: pytest.TempPathFactory) -> Path:
    build = tmp_path_factory.mktemp("fuzz-build")
    make(build, "decode-dump")
    return build / "decode_dump"


# -- the two decoders, in one form ---------------------------------------------------------------------


def _f32(bits: int) -> int | str:
    """A float32's bits; every NaN is one value (Python's float conversion may quiet a signalling NaN)."""
    return "nan" if math.isnan(struct.unpack("<f", struct.pack("<I", bits))[0]) else bits


def _header(h: Header) -> dict[str, int]:
    return {"version": h.version, "msg_type": h.msg_type, "flags": int(h.flags), "seq": h.seq, "ack_seq": h.ack_seq}


def _py_message(msg: Message) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for spec in msg.FIELDS:
        value = getattr(msg, spec.name)
        if spec.kind == "f32":
            out[spec.name] = _f32(struct.unpack("<I", struct.pack("<f", value))[0])
        elif spec.kind == "bytes":
            out[spec.name] = bytes(value).hex()
        elif spec.count > 1:
            out[spec.name] = list(value)
        else:
            out[spec.name] = value
    return out


def _c_message(msg_type: int, fields: dict[str, Any]) -> dict[str, Any]:
    """decode_dump's fields in the Python decoder's terms: strings as UTF-8 with replacement, f32 as above."""
    out = dict(fields)
    for spec in MESSAGE_CLASSES[MsgType(msg_type)].FIELDS:
        if spec.kind in ("str", "vstr"):
            out[spec.name] = bytes.fromhex(fields[spec.name]).decode("utf-8", "replace")
        elif spec.kind == "f32":
            out[spec.name] = _f32(fields[spec.name])
    return out


def python_decode(data: bytes) -> dict[str, Any]:
    """Everything hilstation.protocol makes of data fed at once, in decode_dump's form."""
    dec = MessageDecoder()
    items: list[dict[str, Any]] = []
    for item in dec.feed(data):
        if isinstance(item, Received):
            items.append({"frame": _header(item.header), "message": _py_message(item.message)})
        else:
            entry: dict[str, Any] = {"error": item.kind.value}
            if item.header is not None:
                entry["header"] = _header(item.header)
            items.append(entry)
    stats = dec.stats
    return {"items": items, "stats": {name: getattr(stats, name) for name in STAT_NAMES}}


def c_decode(dump: Path, tmp: Path, inputs: list[bytes]) -> list[dict[str, Any]]:
    files = []
    for i, data in enumerate(inputs):
        path = tmp / f"in-{i}.bin"
        path.write_bytes(data)
        files.append(str(path))
    proc = subprocess.run([str(dump), *files], capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    results = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(results) == len(inputs)
    for result in results:
        for item in result["items"]:
            if "message" in item:
                item.pop("payload")
                item["message"] = _c_message(item["frame"]["msg_type"], item["message"])
    return results


def assert_decoders_agree(dump: Path, tmp: Path, inputs: list[bytes]) -> None:
    for data, c in zip(inputs, c_decode(dump, tmp, inputs), strict=True):
        py = python_decode(data)
        assert c == py, f"input {data.hex()}"


def fix_crcs(data: bytes) -> bytes:
    """data with the CRC of every piece that is a COBS frame made right (the fuzz builds skip the check, so
    most of what the fuzzer found has a wrong one)."""
    pieces = []
    for piece in data.split(b"\x00"):
        try:
            frame = cobs.decode(piece)
        except cobs.CobsError:
            pieces.append(piece)
            continue
        if len(frame) < HEADER_SIZE + CRC_SIZE:
            pieces.append(piece)
            continue
        body = frame[:-CRC_SIZE]
        pieces.append(cobs.encode(body + struct.pack("<I", crc32(body))))
    return b"\x00".join(pieces)


def corpus_inputs() -> list[bytes]:
    files = sorted(p for target in TARGETS for p in (CORPUS / target).iterdir() if p.is_file())
    assert len(files) >= 50
    raw = [p.read_bytes() for p in files]
    return raw + [fix_crcs(d) for d in raw]


# -- (a) the C and Python decoders agree -----------------------------------------------------------------


def test_c_and_python_decoders_agree_on_the_corpus(dump: Path, tmp_path: Path) -> None:
    inputs = corpus_inputs()
    assert_decoders_agree(dump, tmp_path, inputs)
    decoded = [python_decode(d) for d in inputs]
    messages = sum(1 for d in decoded for item in d["items"] if "message" in item)
    kinds = {item.get("error", "message") for d in decoded for item in d["items"]}
    assert messages > 100  # the CRC-fixed inputs reach the payloads
    assert kinds >= {"message", "framing", "crc", "oversize", "bad_version", "unknown_type", "malformed"}
    SUMMARY.append(f"C and Python decoders agree on {len(inputs)} corpus inputs ({messages} messages decoded)")


KNOWN_TYPES = [int(t) for t in MsgType]


@st.composite
def frames(draw: st.DrawFn) -> bytes:
    """A frame with a right CRC: a real message, or any type and payload (unknown types, bad versions, LOG
    lengths past the end...)."""
    if draw(st.booleans()):
        msg = draw(any_message)
        return encode_message(msg, seq=draw(st.integers(0, 65535)), flags=FrameFlag(draw(st.integers(0, 3))))
    msg_type = draw(st.one_of(st.sampled_from(KNOWN_TYPES), st.integers(0, 255)))
    version = draw(st.one_of(st.just(1), st.integers(0, 255)))
    payload = draw(st.binary(max_size=MAX_PAYLOAD))
    seq, ack, flags = draw(st.integers(0, 65535)), draw(st.integers(0, 65535)), draw(st.integers(0, 255))
    return encode_frame_fields(msg_type, seq, ack, flags, payload, version=version)


@st.composite
def damaged(draw: st.DrawFn) -> bytes:
    frame = bytearray(draw(frames()))
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(frame) - 1))
        op = draw(st.sampled_from(["flip", "drop", "insert"]))
        if op == "flip":
            frame[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "drop" and len(frame) > 1:
            del frame[i]
        else:
            frame.insert(i, draw(st.integers(0, 255)))
    return bytes(frame)


def _no_zeros(data: bytes) -> bytes:
    return data.replace(b"\x00", b"\x01")


# pieces at the decoders' edges too: 255 bytes is the longest frame, 256 the shortest oversize run
streams = st.lists(
    st.one_of(
        frames(),
        damaged(),
        st.binary(max_size=40),
        st.just(b"\x00"),
        st.binary(min_size=250, max_size=600).map(_no_zeros),  # oversize runs
        st.sampled_from([254, 255, 256]).flatmap(lambda n: st.binary(min_size=n, max_size=n)).map(_no_zeros),
        st.binary(min_size=MAX_PAYLOAD, max_size=MAX_PAYLOAD).map(lambda p: encode_frame_fields(0x05, 1, 0, 0, p)),
    ),
    max_size=8,
).map(b"".join)
hostile = st.one_of(st.binary(max_size=600), streams)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=hostile)
def test_c_and_python_decoders_agree_on_any_stream(dump: Path, tmp_path: Path, data: bytes) -> None:
    assert_decoders_agree(dump, tmp_path, [data])


# -- (b) one byte at a time is all at once -----------------------------------------------------------------


def _items(items: list[Any]) -> list[Any]:
    return [(i.header, i.message) if isinstance(i, Received) else i for i in items]


@settings(max_examples=300, deadline=None)
@given(data=hostile, cuts=st.lists(st.integers(0, 10_000), max_size=6))
def test_python_decoder_gives_the_same_frames_whatever_the_pieces(data: bytes, cuts: list[int]) -> None:
    whole = MessageDecoder()
    expected = _items(whole.feed(data))
    bytewise = MessageDecoder()
    got: list[Any] = []
    for i in range(len(data)):
        got += bytewise.feed(data[i : i + 1])
    assert _items(got) == expected
    assert bytewise.stats == whole.stats
    pieces = MessageDecoder()
    got = []
    at = sorted({c % (len(data) + 1) for c in cuts} | {0, len(data)})
    for a, b in itertools.pairwise(at):
        got += pieces.feed(data[a:b])
    assert _items(got) == expected
    assert pieces.stats == whole.stats
    # feed_blocks: runs of SAMPLE frames come as SampleBlocks; message by message, the same
    blocks = MessageDecoder()
    flat: list[Any] = []
    for item in blocks.feed_blocks(data):
        flat += [item] if isinstance(item, Received | FrameError) else list(each_received([item]))
    assert _items(flat) == expected
    assert blocks.stats == whole.stats


def test_many_sample_frames_at_once_and_byte_by_byte_agree(dump: Path, tmp_path: Path) -> None:
    """feed_blocks' numpy path starts at 16 SAMPLE frames in one read: a stream of them, damaged here and there."""
    data = bytearray()
    for i in range(64):
        frame = bytearray(
            encode_message(Sample(sample_seq=i, device_time_us=i * 10_000, gyro_raw_lsb=(i, -i, 0)), seq=i)
        )
        if i % 7 == 3:
            frame[5] ^= 0x10  # a CRC error in the middle of the block
        data += frame
    assert_decoders_agree(dump, tmp_path, [bytes(data)])
    whole, blocks = MessageDecoder(), MessageDecoder()
    expected = [i for i in whole.feed(bytes(data)) if isinstance(i, Received)]
    got = list(each_received(i for i in blocks.feed_blocks(bytes(data)) if not isinstance(i, FrameError)))
    assert [(r.header, r.message) for r in got] == [(r.header, r.message) for r in expected]
    assert len(expected) == 64 - 9


# -- libFuzzer -------------------------------------------------------------------------------------------


def test_seed_corpus_is_up_to_date() -> None:
    proc = subprocess.run(
        [sys.executable, str(PROTO / "gen" / "fuzz_seeds.py"), "--check"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stderr


def test_corpus_is_small() -> None:
    files = [p for target in TARGETS for p in (CORPUS / target).iterdir()]
    assert len(files) <= 400  # seeds and the inputs that add an edge (make fuzz-merge), not a campaign's all
    assert sum(p.stat().st_size for p in files) < 256 * 1024


@pytest.mark.slow
def test_libfuzzer_targets_run_clean_on_the_corpus_and_beyond(tmp_path: Path) -> None:
    if shutil.which("clang") is None:
        pytest.fail("clang not found: install Debian's clang and libclang-rt-14-dev (tools/test.sh does)")
    out = make(tmp_path, "fuzz-smoke", FUZZ_RUNS=str(FUZZ_RUNS))
    figures = []
    for target in TARGETS:
        done = re.search(rf"^{target}: Done (\d+) runs in (\d+) second", out, re.M)
        cov = re.search(rf"^{target}: #\d+\s+DONE\s+cov: (\d+) ft: (\d+)", out, re.M)
        assert done and cov, out
        assert int(done.group(1)) == FUZZ_RUNS
        assert int(cov.group(1)) > 100, out  # the corpus reached the payloads, not only the framing
        figures.append(f"{target} cov {cov.group(1)}")
    assert not list((tmp_path / "fuzz" / "artifacts").rglob("*-*")), "a crash or leak was written"
    SUMMARY.append(f"libFuzzer (ASan, UBSan): {FUZZ_RUNS} runs per target clean; " + ", ".join(figures))


# -- the fuzzing build mode stays out of what ships ------------------------------------------------------


def test_no_firmware_or_host_build_defines_the_fuzzing_mode(tmp_path: Path) -> None:
    shipped = ["lpc1768-bin", "qemu-elf", "fw-host", "arm-size", "test"]
    plan = make(tmp_path, "-n", "-B", *shipped)
    assert "hs_frame.c" in plan and "arm-none-eabi-gcc" in plan  # the plan holds the compile lines
    assert "FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION" not in plan
    assert "FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION" in make(tmp_path, "-n", "-B", "fuzz-build")
    # and the image and the host device refuse to compile with it, whoever sets it
    for source, cc in (("fw/target/hs_main.c", "arm-none-eabi-gcc"), ("fw/host/hs_fw_host.c", "gcc")):
        args = [cc, "-DFUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION", "-Ic", "-Ifw", "-Ifw/target", "-Ifw/drivers"]
        proc = subprocess.run([*args, "-fsyntax-only", source], cwd=PROTO, capture_output=True, text=True, check=False)
        assert proc.returncode != 0 and "for the fuzz/ targets only" in proc.stderr, (source, proc.stderr)
