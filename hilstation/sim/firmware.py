"""The simulated board's firmware: what the mbed runs, as PROTOCOL.md specifies it.

Pure logic driven by the caller: `receive(bytes, now_us)` for what the UART received, `advance(now_us)`
to let time pass (sampling, STATUS, timeouts, reboots), and `tx` holds the frames waiting for the UART.
No I/O besides the flash store it is given, no threads, no clock of its own: the same inputs at the same
simulated times give the same bytes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.filters import FilterChain, FilterParams
from hilstation.filters.board import params_from_board
from hilstation.filters.chain import ChainOutput
from hilstation.protocol import (
    PARAM_SPECS,
    PARAMS_BY_NAME,
    PROTOCOL_MAJOR,
    SCHEMA_HASH,
    FrameError,
    Header,
    Message,
    MessageDecoder,
    Received,
    encode_frame,
    encode_payload,
    from_bits,
)
from hilstation.protocol.codec import pack_sample
from hilstation.protocol.frame import ErrorKind, encode_frame_fields
from hilstation.protocol.layout import Direction
from hilstation.protocol.messages import (
    REBOOT_MAGIC,
    Ack,
    FrameFlag,
    Hello,
    LoadDefaults,
    Log,
    LogLevel,
    MsgType,
    Nack,
    NackReason,
    ParamDescribe,
    ParamGet,
    ParamSet,
    ParamSetResult,
    ParamType,
    Reboot,
    ResultCode,
    SampleFlag,
    Save,
    SaveResult,
    Status,
    StatusFlag,
    StatusRequest,
    StreamMask,
    StreamStart,
    StreamStop,
    TxnAbort,
    TxnBegin,
    TxnCommit,
    TxnResult,
)
from hilstation.protocol.sample_block import SAMPLE_ROW, encode_sample_frames
from hilstation.sim import flash as flashlib
from hilstation.sim.identity import (
    ACCEL_LSB_PER_G,
    FW_VERSION,
    GYRO_LSB_PER_DPS,
    TEMP_LSB_PER_DEGC,
    TEMP_OFFSET_DEGC,
    RawPayload,
    boot_id,
    device_info,
    device_uid,
)
from hilstation.sim.options import SimOptions
from hilstation.sim.param_table import ParamTable
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorBlock, SensorSimulator
from hilstation.sim.tx_buffer import REPLY_RESERVE, TxBuffer

TX_BUFFER_BYTES = 2048
REBOOT_DELAY_US = 20_000  # the firmware lets the UART drain the ACK before it resets
SAVE_STALL_US = 100_000  # an LPC1768 sector erase + program stalls the CPU; no sample is read meanwhile
TXN_TIMEOUT_US = 5_000_000
STATUS_PERIOD_US = 1_000_000
# every SAMPLE frame has this many bytes on the wire: COBS adds exactly one byte to anything shorter than 254
SAMPLE_FRAME_BYTES = len(
    encode_frame_fields(MsgType.SAMPLE, 0, 0, 0, pack_sample(0, 0, (0, 0, 0), (0, 0, 0), 0, 0, 0, 0.0, 0.0))
)
STATUS_1_1_BYTES = len(encode_payload(Status())) - 4  # before 1.2 appended samples_out_of_cal
# every STATUS frame's bytes on the wire from a firmware of protocol 1.minor (its payload 1.1's before 1.2)
STATUS_FRAME_BYTES = {
    minor: len(encode_frame(Header(MsgType.STATUS, 0, 0, FrameFlag(0)), encode_payload(Status())[:size]))
    for minor, size in ((0, STATUS_1_1_BYTES), (1, STATUS_1_1_BYTES), (2, len(encode_payload(Status()))))
}
UNSEEN_BLOCK = 60_000  # samples made at once while nobody sees them: ten minutes at 100 Hz, 10 MB of arrays
_ID = {name: spec.id for name, spec in PARAMS_BY_NAME.items()}
_LENGTH_NAMES = ("gyro_median_len", "gyro_avg_len", "accel_median_len", "accel_avg_len")


@dataclass
class Counters:
    """What STATUS reports, reset at every boot."""

    samples_produced: int = 0
    samples_dropped: int = 0
    frames_dropped: int = 0
    nacks_sent: int = 0
    device_dropped: int = 0  # of samples_dropped, those the device_drop fault removed
    samples_out_of_cal: int = 0  # compensated at a clipped die temperature (thermal_t_min_c/max_c)


class Firmware:
    """The board's firmware. Times are microseconds of simulated time since the simulation started."""

    def __init__(self, options: SimOptions, flash: flashlib.FlashStore, *, now_us: int = 0) -> None:
        self.options = options
        self.flash = flash
        self.uid = device_uid(options.name, options.seed)
        self.profile = load_profile(options.profile)
        self.sensors = SensorSimulator(
            self.profile,
            seed=options.seed,
            orientation=options.orientation,
            motion=options.motion,
            thermal=options.thermal,
            divider=from_bits(ParamType.U32, PARAMS_BY_NAME["sample_rate_divider"].default_bits),  # type: ignore[arg-type]
        )
        self._fault_rng = np.random.default_rng([options.seed, 0xFA17])
        self.tx = TxBuffer(TX_BUFFER_BYTES)
        self.saves = 0
        self.boots = 0
        self.requests_seen: dict[str, int] = {}  # per request type, since power-on of the simulation
        self.minor = int(options.protocol.split(".")[1])  # 0: a 1.0 firmware, as boards ran before 1.1
        self._resets = [round(at * 1e6) for at in options.resets if at * 1e6 > now_us]  # the reset fault
        # the counter lie (seq_jump): (simulated us, steps), applied to the first sample read at or after it
        self._seq_jumps = [(round(j.at_s * 1e6), j.steps) for j in options.seq_jumps if j.at_s * 1e6 > now_us]
        self._power_on(now_us)

    # -- power and boot -----------------------------------------------------------------------------

    def _power_on(self, now_us: int) -> None:
        """Reset: everything volatile is lost; parameters come back from flash."""
        if self.boots:
            # the sensors kept running while the MCU rebooted: skip what was not read
            period = self.sensors.sample_period_us
            skipped = int(self.options.boot_ms * 1000 // period)
            if skipped:
                self.sensors.next_block(skipped)
        self.boots += 1
        self.boot_id = boot_id(self.uid, self.boots)
        self.tx.clear()
        self.tx.highwater = 0
        self.boot_us = now_us
        self.ready_us = now_us + int(self.options.boot_ms * 1000)
        self.ready = False
        self.decoder = MessageDecoder()
        self.counters = Counters()
        self.seq = 0
        self.sample_seq = 0
        self.streams = StreamMask(0)
        self.hello_seen = False
        self._cache: tuple[tuple[int, int, bytes], Message | RawPayload] | None = None
        self._reboot_at: int | None = None
        self._save_stall_until = 0
        self._last_request_us = now_us
        self.flash_error = False
        try:
            newest = flashlib.load_newest(self.flash, SCHEMA_HASH)
        except flashlib.FlashError:
            newest = None
        self.flash_error = newest is None  # PROTOCOL.md 5.4: no valid slot at boot sets FLASH_ERROR
        self.flash_slot = 255 if newest is None else newest[0]
        self._boot_note = (
            "defaults (no valid flash image)"
            if newest is None
            else f"flash slot {'AB'[newest[0]]} (save {newest[1].save_counter})"
        )
        self.table = ParamTable(None if newest is None else newest[1].values)
        self._apply_sensor_params()
        self.chain = FilterChain(self._filter_params())
        self.out_of_cal = False  # the latest sample's die temperature was outside the thermal calibration
        self._filter_reset = True
        self.next_sample_us = self.ready_us
        # STATUS goes out at every whole second of uptime
        self.next_status_us = now_us + (self.ready_us - now_us) // STATUS_PERIOD_US * STATUS_PERIOD_US
        self.next_status_us += STATUS_PERIOD_US

    def _become_ready(self) -> None:
        self.ready = True
        if self.minor >= 1:
            self.tx.offer(b"\x00")  # PROTOCOL.md 6.4: ends a frame the reset cut short, before the boot's first
        name = self.options.name or "sim"
        self._log(
            LogLevel.INFO,
            f"hilstation-sim fw {'.'.join(map(str, FW_VERSION))} '{name}' profile {self.options.profile} "
            f"seed {self.options.seed}: parameters from {self._boot_note}",
        )

    def device_time_us(self, now_us: int) -> int:
        return now_us - self.boot_us

    # -- time ---------------------------------------------------------------------------------------

    def _next_reset_us(self) -> int | None:
        """When the MCU next resets: after a REBOOT request, or by the reset fault."""
        times = [t for t in (self._reboot_at, self._resets[0] if self._resets else None) if t is not None]
        return min(times) if times else None

    def waits_on_time(self) -> bool:
        """Something only the passing of time ends: booting, a requested reboot, an open transaction's timeout.

        A host at speed=max that reads nothing lets time pass only then (SimDevice.read_now)."""
        return not self.ready or self._reboot_at is not None or self.table.txn_open

    def next_event_us(self) -> int:
        """When advance() next has something to do."""
        reset = self._next_reset_us()
        if reset is not None:
            return min(reset, self.next_sample_us)
        if not self.ready:
            return self.ready_us
        return min(self.next_sample_us, self.next_status_us)

    def advance(self, now_us: int) -> None:
        """Run the firmware up to now_us: samples, STATUS, transaction timeouts, reboots."""
        while True:
            reset = self._next_reset_us()
            if reset is not None and reset <= min(now_us, self.next_sample_us):
                if self._resets and self._resets[0] == reset:
                    self._resets.pop(0)
                self._power_on(reset)
                continue
            if not self.ready:
                if self.ready_us > now_us:
                    return
                self._become_ready()
                continue
            if self.table.txn_open and now_us - self._last_request_us >= TXN_TIMEOUT_US:
                self.table.abort_any()
                self._log(LogLevel.WARNING, f"transaction aborted: no request for {TXN_TIMEOUT_US // 1000000} s")
            if self.next_status_us <= min(now_us, self.next_sample_us):
                if self.streams & StreamMask.STATUS:
                    self._send(self._status_message(), unsolicited=True)
                self.next_status_us += STATUS_PERIOD_US
                continue
            while self._seq_jumps and self._seq_jumps[0][0] <= self.next_sample_us:
                self.sample_seq = (self.sample_seq + self._seq_jumps.pop(0)[1]) & 0xFFFFFFFF
            if self.next_sample_us > now_us:
                return
            unseen = self.tx.sink is not None  # STATUS frames nobody sees are counted after each block
            limit = now_us if unseen else min(now_us, self.next_status_us - 1)
            if reset is not None:
                limit = min(limit, reset - 1)
            if self._seq_jumps:
                limit = min(limit, self._seq_jumps[0][0] - 1)
            period = self.sensors.sample_period_us
            n = min(UNSEEN_BLOCK if unseen else 1000, (limit - self.next_sample_us) // period + 1)
            self._produce(max(1, n))
            if unseen:
                self._statuses_unseen(self.next_sample_us - period)

    def _produce(self, n: int) -> None:
        period = self.sensors.sample_period_us
        block = self.sensors.next_block(n)
        out = self.chain.process(block.gyro_raw_lsb, block.accel_raw_lsb, block.temp_raw_lsb)
        self.counters.samples_out_of_cal += int(np.count_nonzero(out.thermal_clipped))
        if n:
            self.out_of_cal = bool(out.thermal_clipped[-1])
        faults = self._fault_rng.random(n) < self.options.device_drop if self.options.device_drop else None
        t_us = self.next_sample_us + np.arange(n, dtype=np.int64) * period
        lost = t_us < self._save_stall_until
        if faults is not None:
            self.counters.device_dropped += int(np.count_nonzero(faults & ~lost))
            lost |= faults
        self.counters.samples_produced += n
        self.counters.samples_dropped += int(np.count_nonzero(lost))
        streaming = bool(self.streams & StreamMask.SAMPLE)
        sent = np.flatnonzero(~lost) if streaming else np.zeros(0, dtype=np.intp)
        if self.tx.sink is not None:
            # nobody can see them (tx.sink set): each takes its frame seq and bytes, without being framed; the
            # sensors and the filter chain have run, so their state is the board's
            if len(sent):
                self.tx.sink(len(sent) * SAMPLE_FRAME_BYTES)
        elif len(sent):
            # every frame takes a frame seq; those the full buffer cannot take are dropped (counted)
            frames = encode_sample_frames(self._sample_rows(block, out, t_us, sent))
            taken = self.tx.offer_frames(frames, SAMPLE_FRAME_BYTES, reserve=REPLY_RESERVE)
            self.counters.samples_dropped += len(sent) - taken
        self._filter_reset = False
        self.sample_seq = (self.sample_seq + n) & 0xFFFFFFFF
        self.seq = (self.seq + len(sent)) & 0xFFFF
        self.next_sample_us += n * period

    def _sample_rows(
        self, block: SensorBlock, out: ChainOutput, t_us: npt.NDArray[np.int64], sent: npt.NDArray[np.intp]
    ) -> npt.NDArray[np.void]:
        """The SAMPLE frames' contents (SAMPLE_ROW) of the block's reads at indices `sent`."""
        flags = np.full(len(t_us), int(SampleFlag.PARAMS_DIRTY if self.table.dirty else SampleFlag(0)), np.uint16)
        flags[(np.abs(block.gyro_raw_lsb.astype(np.int32)) >= 32767).any(axis=1)] |= int(SampleFlag.GYRO_SATURATED)
        flags[(np.abs(block.accel_raw_lsb.astype(np.int32)) >= 4095).any(axis=1)] |= int(SampleFlag.ACCEL_SATURATED)
        if self._filter_reset:
            flags[0] |= int(SampleFlag.FILTER_RESET)  # the restart happened at this block's first sample
        flags[out.thermal_clipped] |= int(SampleFlag.THERMAL_CLIPPED)
        rows = np.empty(len(sent), dtype=SAMPLE_ROW)
        rows["frame_seq"] = (self.seq + np.arange(len(sent))) & 0xFFFF
        rows["sample_seq"] = (self.sample_seq + sent) & 0xFFFFFFFF
        rows["device_time_us"] = t_us[sent] - self.boot_us
        rows["gyro_raw_lsb"] = block.gyro_raw_lsb[sent]
        rows["accel_raw_lsb"] = block.accel_raw_lsb[sent]
        rows["temp_raw_lsb"] = block.temp_raw_lsb[sent]
        rows["sample_flags"] = flags[sent]
        rows["param_generation"] = self.table.generation
        rows["pitch_deg"] = out.pitch_deg[sent]
        rows["roll_deg"] = out.roll_deg[sent]
        return rows

    def _statuses_unseen(self, until_us: int) -> None:
        """The periodic STATUS frames due up to until_us, while nobody can see them (tx.sink set): each takes
        a frame sequence number and its bytes, as sending it would."""
        if self.next_status_us > until_us:
            return
        due = (until_us - self.next_status_us) // STATUS_PERIOD_US + 1
        if self.streams & StreamMask.STATUS:
            self.seq = (self.seq + due) & 0xFFFF
            if self.tx.sink is not None:
                self.tx.sink(due * STATUS_FRAME_BYTES[self.minor])
        self.next_status_us += due * STATUS_PERIOD_US

    # -- sending ------------------------------------------------------------------------------------

    def _frame(self, msg: Message | RawPayload, *, ack_seq: int = 0, reply: bool = False) -> bytes:
        header = Header(msg.TYPE, self.seq, ack_seq, FrameFlag.REPLY if reply else FrameFlag(0))
        self.seq = (self.seq + 1) & 0xFFFF
        return encode_frame(header, msg.data if isinstance(msg, RawPayload) else encode_payload(msg))

    def _send(self, msg: Message | RawPayload, *, unsolicited: bool, ack_seq: int = 0) -> bool:
        """Queue a frame; unsolicited frames leave room for a reply. False (and counted) when it did not fit."""
        frame = self._frame(msg, ack_seq=ack_seq, reply=not unsolicited)
        if self.tx.offer(frame, reserve=REPLY_RESERVE if unsolicited else 0):
            return True
        self.counters.frames_dropped += 1  # samples do not come this way; they count as samples_dropped
        return False

    def _log(self, level: LogLevel, text: str) -> None:
        raw = text.encode()[:200].decode("utf-8", "ignore")
        self._send(
            Log(level=level, device_time_ms=self.device_time_us(self.next_sample_us) // 1000, text=raw),
            unsolicited=True,
        )

    def _status(self, now_us: int | None = None) -> Status:
        """STATUS as of now_us (a STATUS_REQUEST), or of the periodic STATUS being sent."""
        stats = self.decoder.stats
        flags = StatusFlag(0)
        if self.table.dirty:
            flags |= StatusFlag.PARAMS_DIRTY
        if self.streams & StreamMask.SAMPLE:
            flags |= StatusFlag.SAMPLING
        if self.table.txn_open:
            flags |= StatusFlag.TXN_OPEN
        if self.flash_error:
            flags |= StatusFlag.FLASH_ERROR
        if self.out_of_cal:
            flags |= StatusFlag.OUT_OF_CAL
        c = self.counters
        return Status(
            uptime_ms=((self.next_status_us if now_us is None else now_us) - self.boot_us) // 1000,
            samples_produced=c.samples_produced & 0xFFFFFFFF,
            samples_dropped=c.samples_dropped & 0xFFFFFFFF,
            frames_dropped=c.frames_dropped & 0xFFFFFFFF,
            rx_frames_ok=stats.frames_ok & 0xFFFFFFFF,
            rx_crc_errors=stats.crc & 0xFFFFFFFF,
            rx_framing_errors=stats.framing & 0xFFFFFFFF,
            rx_oversize=stats.oversize & 0xFFFFFFFF,
            rx_bad_version=stats.bad_version & 0xFFFFFFFF,
            rx_unknown_type=stats.unknown_type & 0xFFFFFFFF,
            nacks_sent=c.nacks_sent & 0xFFFFFFFF,
            tx_highwater_bytes=min(self.tx.highwater, TX_BUFFER_BYTES),
            param_generation=self.table.generation,
            status_flags=int(flags),
            flash_slot=self.flash_slot,
            rx_malformed=stats.malformed & 0xFFFFFFFF,
            samples_out_of_cal=c.samples_out_of_cal & 0xFFFFFFFF,
        )

    def _status_message(self, now_us: int | None = None) -> Status | RawPayload:
        """STATUS in the layout of the protocol the firmware speaks (1.0 and 1.1: without samples_out_of_cal)."""
        status = self._status(now_us)
        if self.minor >= 2:
            return status
        return RawPayload(MsgType.STATUS, encode_payload(status)[:STATUS_1_1_BYTES])

    # -- receiving ----------------------------------------------------------------------------------

    @property
    def _listening(self) -> bool:
        """Reading requests: booted, and (since 1.1) not between a REBOOT ACK and the reset."""
        return self.ready and (self._reboot_at is None or self.minor < 1)

    def receive(self, data: bytes, now_us: int) -> None:
        """Bytes the UART received at now_us (call advance(now_us) first). Ignored while booting, and from the
        REBOOT ACK to the reset (PROTOCOL.md 6.4; a 1.0 firmware went on answering until the reset)."""
        if not self._listening:
            return
        for item in self.decoder.feed(data):
            if not self._listening:
                return  # the rest of the chunk came after a REBOOT ACK: not read
            if isinstance(item, FrameError):
                self._refuse(item)
            else:
                self._request(item, now_us)

    def _nack(self, reason: NackReason, header: Header, detail: int = 0) -> None:
        self.counters.nacks_sent += 1
        self._send(
            Nack(reason=reason, request_type=header.msg_type, detail=detail), unsolicited=False, ack_seq=header.seq
        )

    def _refuse(self, error: FrameError) -> None:
        if error.header is None:
            return  # CRC or framing: nothing in the frame can be trusted, not even its seq; counted
        reason = {
            ErrorKind.BAD_VERSION: NackReason.BAD_VERSION,
            ErrorKind.UNKNOWN_TYPE: NackReason.UNKNOWN_TYPE,
            ErrorKind.MALFORMED: NackReason.MALFORMED,
        }[error.kind]
        detail = (PROTOCOL_MAJOR << 8 | self.minor) if reason is NackReason.BAD_VERSION else 0
        self._nack(reason, error.header, detail)

    def _request(self, item: Received, now_us: int) -> None:
        header, msg = item.header, item.message
        if msg.DIRECTION is Direction.DEVICE:
            self._nack(NackReason.NOT_A_REQUEST, header)
            return
        self._last_request_us = now_us
        name = MsgType(header.msg_type).name
        self.requests_seen[name] = self.requests_seen.get(name, 0) + 1
        trigger = self.options.reset_on
        if trigger is not None and name == trigger.msg_type and self.requests_seen[name] == trigger.count:
            self._resets = sorted([*self._resets, now_us + max(1, round(trigger.after_s * 1e6))])
        if isinstance(msg, Hello):
            self.hello_seen = True
            self._cache = None
            info = device_info(
                self.uid,
                self.minor,
                sample_period_us=self.sensors.sample_period_us,
                tx_buffer_bytes=TX_BUFFER_BYTES,
                boot_id=self.boot_id,
                uptime_ms=(now_us - self.boot_us) // 1000,
                overrides=self.options.info,
            )
            self._send(info, unsolicited=False, ack_seq=header.seq)
            return
        if not self.hello_seen:
            self._nack(NackReason.WRONG_STATE, header)
            return
        key = (header.seq, header.msg_type, encode_payload(msg))
        if self._cache is not None and self._cache[0] == key:
            self._send(self._cache[1], unsolicited=False, ack_seq=header.seq)  # a retry: answer, do not redo
            return
        reply = self._execute(msg, now_us)
        if reply is None:
            return
        self._cache = (key, reply)
        self._send(reply, unsolicited=False, ack_seq=header.seq)

    def _execute(self, msg: Message, now_us: int) -> Message | RawPayload | None:
        if isinstance(msg, StreamStart | StreamStop):
            if msg.streams & ~0x03:
                return Ack(request_type=msg.TYPE, result=ResultCode.BAD_ARGUMENT, detail=int(self.streams))
            if isinstance(msg, StreamStart):
                self.streams |= StreamMask(msg.streams)
            else:
                self.streams &= ~StreamMask(msg.streams)
            return Ack(request_type=msg.TYPE, result=ResultCode.OK, detail=int(self.streams))
        if isinstance(msg, StatusRequest):
            return self._status_message(now_us)
        if isinstance(msg, ParamDescribe):
            return self.table.describe(msg.index)
        if isinstance(msg, ParamGet):
            return self.table.value_of(msg.param_id)
        if isinstance(msg, ParamSet):
            outcome = self.table.set(msg.param_id, msg.param_type, msg.value_bits)
            self._params_changed(outcome.changed_ids, now_us)
            return ParamSetResult(
                param_id=msg.param_id,
                result=outcome.result,
                param_type=0 if outcome.spec is None else outcome.spec.type,
                value_bits=outcome.value_bits,
                generation=self.table.generation,
                staged=int(outcome.staged),
            )
        if isinstance(msg, TxnBegin | TxnCommit | TxnAbort):
            if isinstance(msg, TxnBegin):
                txn = self.table.begin(msg.txn_id)
            elif isinstance(msg, TxnCommit):
                txn = self.table.commit(msg.txn_id, msg.staged_crc)
                self._params_changed(txn.changed_ids, now_us)
            else:
                txn = self.table.abort(msg.txn_id)
            return TxnResult(
                txn_id=msg.txn_id,
                request_type=msg.TYPE,
                result=txn.result,
                staged_count=min(txn.staged_count, 255),
                generation=self.table.generation,
                staged_crc=txn.staged_crc,
            )
        if isinstance(msg, Save):
            return self._save(now_us)
        if isinstance(msg, LoadDefaults):
            if self.table.txn_open:
                return Ack(request_type=msg.TYPE, result=ResultCode.BUSY, detail=self.table.generation)
            self._params_changed(self.table.load_defaults(), now_us)
            return Ack(request_type=msg.TYPE, result=ResultCode.OK, detail=self.table.generation)
        if isinstance(msg, Reboot):
            if msg.magic != REBOOT_MAGIC:
                return Ack(request_type=msg.TYPE, result=ResultCode.BAD_ARGUMENT)
            self._reboot_at = now_us + REBOOT_DELAY_US
            return Ack(request_type=msg.TYPE, result=ResultCode.OK)
        raise AssertionError(f"unhandled request {msg.TYPE.name}")  # every host message is handled above

    def _save(self, now_us: int) -> SaveResult | None:
        if self.table.txn_open:
            return SaveResult(result=ResultCode.BUSY, slot=255, generation=self.table.generation)
        self.saves += 1
        cut = self.saves == self.options.power_cut_on_save
        try:
            slot, image = flashlib.save(self.flash, SCHEMA_HASH, self.table.persistent_values(), cut=cut)
        except flashlib.FlashError:
            self.flash_error = True
            return SaveResult(result=ResultCode.FLASH_ERROR, slot=255, generation=self.table.generation)
        if cut:
            self._power_on(now_us)  # the power went halfway through the write: no reply, a fresh boot
            return None
        self.table.saved()
        self.flash_slot = slot
        self.flash_error = False
        self._save_stall_until = now_us + SAVE_STALL_US
        return SaveResult(
            result=ResultCode.OK,
            slot=slot,
            generation=self.table.generation,
            save_counter=image.save_counter,
            image_crc=int.from_bytes(flashlib.encode_image(image)[-4:], "little"),
        )

    # -- parameters in effect ----------------------------------------------------------------------

    def _value(self, name: str) -> float | int:
        return from_bits(PARAMS_BY_NAME[name].type, self.table.active[_ID[name]])

    def _filter_params(self) -> FilterParams:
        params = params_from_board(
            self.table.active,
            ts_s=self.sensors.sample_period_us / 1e6,
            gyro_lsb_per_dps=GYRO_LSB_PER_DPS,
            accel_lsb_per_g=ACCEL_LSB_PER_G,
            temp_lsb_per_degc=TEMP_LSB_PER_DEGC,
            temp_offset_degc=TEMP_OFFSET_DEGC,
        )
        if self.options.filter_fault:  # the deliberate fault: a firmware whose constant is off by 0.01
            params = dataclasses.replace(params, b=max(0.0, params.b - 0.01))
        return params

    def _apply_sensor_params(self) -> None:
        self.sensors.set_divider(int(self._value("sample_rate_divider")))
        self.sensors.set_dlpf(int(self._value("gyro_dlpf_cfg")))

    def _params_changed(self, changed: tuple[int, ...], now_us: int) -> None:
        """Put a committed change into effect before the next sample."""
        if not changed:
            return
        names = {spec.name for spec in PARAM_SPECS if spec.id in changed}
        if names & {"sample_rate_divider", "gyro_dlpf_cfg"}:
            self._apply_sensor_params()
            if "sample_rate_divider" in names:
                self.next_sample_us = now_us + self.sensors.sample_period_us
        # PROTOCOL.md 5.1: a window-length change restarts that filter; a new b, bias or rate continues it
        if self.chain.retune(self._filter_params()) or names & set(_LENGTH_NAMES):
            self._filter_reset = True
