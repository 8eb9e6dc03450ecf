"""UART0 (UM10360 chapter 14): the divisor latch and fractional divider, line control, 16-byte receive and
transmit FIFOs with the receive trigger level, the character timeout, the THRE interrupt, line status.

The line runs at the baud rate the registers give (PCLK / (16 x DL x (1 + DIVADDVAL / MULVAL))): a byte
takes its frame's bits at that rate to arrive or to leave. The far end is the mbed interface chip's USB
serial port (a pty here) at `link_baud`; a UART more than 2% off it loses every byte, as a real link would
garble them, and says so once on stderr.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from hilstation.emu.clock import Clock
from hilstation.emu.lpc1768.syscon import SystemControl
from hilstation.emu.mmio import EmulatorError, Peripheral

IRQ = 5  # UART0 (UM10360 chapter 6)
FIFO_BYTES = 16
TRIGGER = {0: 1, 1: 4, 2: 8, 3: 14}  # FCR bits 7:6 (14.4.6)
LSR_RDR, LSR_OE, LSR_THRE, LSR_TEMT = 0x01, 0x02, 0x20, 0x40
IER_RBR, IER_THRE, IER_RLS = 1, 2, 4
IIR_RLS, IIR_RDA, IIR_CTI, IIR_THRE = 0b011, 0b010, 0b110, 0b001
CTI_CHARS = 4.0  # the character timeout: 3.5 to 4.5 character times without activity (14.4.5)
BAUD_TOLERANCE = 0.02


class Uart0(Peripheral):
    name = "UART0"

    def __init__(
        self,
        clock: Clock,
        syscon: SystemControl,
        out: Callable[[bytes], None],
        link_baud: int,
        notice: Callable[[str], None],
    ) -> None:
        super().__init__(0x4000C000, 0x4000)
        self.clock, self.syscon, self.out, self.link_baud, self.notice = clock, syscon, out, link_baud, notice
        self.lcr, self.dll, self.dlm, self.ier, self.fdr, self.ter, self.scr = 0, 1, 0, 0, 0x10, 0x80, 0
        self.fifo_on, self.trigger = False, 1
        self.rx: deque[int] = deque()
        self.rx_line: deque[int] = deque()  # from the host, not yet on the wire
        self.rx_next_ns: float | None = None  # when the byte on the wire is in
        self.rx_activity_ns = 0.0
        self.overrun = False
        self.overruns = 0
        self.tx: deque[int] = deque()
        self.tx_byte: int | None = None  # in the shift register
        self.tx_done_ns = 0.0
        self.thre_pending = False
        self.lost = 0
        self.configured = False  # the divisor was written
        self._warned = False
        ref = "UM10360 14.4"
        self.add("U0RBR/THR/DLL", 0x00, f"{ref}.1-14.4.3", self._read_0, self._write_0, widths=(1, 4))
        self.add("U0DLM/IER", 0x04, f"{ref}.3-14.4.4", self._read_4, self._write_4, widths=(1, 4))
        self.add("U0IIR/FCR", 0x08, f"{ref}.5-14.4.6", self._read_iir, self._write_fcr, widths=(1, 4))
        self.add("U0LCR", 0x0C, f"{ref}.7", lambda: self.lcr, self._write_lcr, widths=(1, 4))
        self.add("U0LSR", 0x14, f"{ref}.9", self._read_lsr, None, widths=(1, 4))
        self.add("U0SCR", 0x1C, f"{ref}.10", lambda: self.scr, lambda v: setattr(self, "scr", v & 0xFF), widths=(1, 4))
        self.add("U0FDR", 0x28, f"{ref}.12", lambda: self.fdr, self._write_fdr, widths=(1, 4))
        self.add("U0TER", 0x30, f"{ref}.14", lambda: self.ter, lambda v: setattr(self, "ter", v & 0x80), widths=(1, 4))

    # -- the line -----------------------------------------------------------------------------------------

    def baud(self) -> float:
        divisor = 256 * self.dlm + self.dll
        mul, add = self.fdr >> 4, self.fdr & 0xF
        if divisor == 0:
            return 0.0
        return self.syscon.pclk_hz("UART0") / (16 * divisor * (1 + add / mul))

    def char_ns(self) -> float:
        bits = 1 + 5 + (self.lcr & 3) + (1 if self.lcr & 8 else 0) + (2 if self.lcr & 4 else 1)
        baud = self.baud()
        return bits * 1e9 / baud if baud else float("inf")

    def _link_ok(self) -> bool:
        baud = self.baud()
        ok = self.syscon.powered("UART0") and abs(baud / self.link_baud - 1) <= BAUD_TOLERANCE
        if not ok and self.configured and not self._warned:  # before its set-up, bytes are lost without a word
            self._warned = True
            self.notice(f"UART0 at {baud:,.0f} baud, the link at {self.link_baud:,}: bytes are lost")
        return ok

    def receive(self, data: bytes) -> None:
        """Bytes the host sent: they arrive one frame time apart."""
        self.rx_line.extend(data)
        if self.rx_next_ns is None and self.rx_line:
            self.rx_next_ns = self.clock.now_ns + self.char_ns()

    def next_event_ns(self) -> float | None:
        cti = self._cti_ns()
        times = [t for t in (self.rx_next_ns, cti if cti is not None and cti > self.clock.now_ns else None) if t]
        if self.tx_byte is not None:
            times.append(self.tx_done_ns)
        return min(times) if times else None

    def _cti_ns(self) -> float | None:
        return self.rx_activity_ns + CTI_CHARS * self.char_ns() if self.rx else None

    def update(self) -> None:
        now = self.clock.now_ns
        while self.rx_next_ns is not None and self.rx_next_ns <= now:
            self._arrive(self.rx_line.popleft(), self.rx_next_ns)
            self.rx_next_ns = self.rx_next_ns + self.char_ns() if self.rx_line else None
        while self.tx_byte is not None and self.tx_done_ns <= now:
            if self._link_ok():
                self.out(bytes([self.tx_byte]))
            else:
                self.lost += 1
            self.tx_byte = None
            self._shift(self.tx_done_ns)

    def _arrive(self, byte: int, at_ns: float) -> None:
        if not self._link_ok():
            self.lost += 1
            return
        if len(self.rx) >= (FIFO_BYTES if self.fifo_on else 1):
            self.overrun = True  # the byte in the shift register is lost (14.4.9, OE)
            self.overruns += 1
            return
        self.rx.append(byte)
        self.rx_activity_ns = at_ns

    def _shift(self, at_ns: float) -> None:
        """The transmitter takes the next byte of the FIFO into its shift register."""
        if self.tx_byte is not None or not self.tx or not self.ter & 0x80:
            return
        self.tx_byte = self.tx.popleft()
        self.tx_done_ns = at_ns + self.char_ns()
        if not self.tx:
            self.thre_pending = True

    # -- interrupts ---------------------------------------------------------------------------------------

    def _source(self) -> int | None:
        """The highest-priority pending interrupt the IER lets through (14.4.5, table of priorities)."""
        self.update()
        if self.ier & IER_RLS and self.overrun:
            return IIR_RLS
        if self.ier & IER_RBR and self.rx:
            if len(self.rx) >= self.trigger:
                return IIR_RDA
            cti = self._cti_ns()
            if cti is not None and self.clock.now_ns >= cti:
                return IIR_CTI
        if self.ier & IER_THRE and self.thre_pending:
            return IIR_THRE
        return None

    def irq_line(self) -> bool:
        return self._source() is not None

    # -- registers ----------------------------------------------------------------------------------------

    def _dlab(self) -> bool:
        return bool(self.lcr & 0x80)

    def _read_0(self) -> int:
        if self._dlab():
            return self.dll
        self.update()
        if not self.rx:
            return 0  # an empty FIFO reads its last byte on the part; nothing relies on it
        self.rx_activity_ns = self.clock.now_ns
        return self.rx.popleft()

    def _write_0(self, value: int) -> None:
        if self._dlab():
            self.dll = value & 0xFF
            self.configured = True
            return
        self.update()
        if len(self.tx) >= (FIFO_BYTES if self.fifo_on else 1):
            raise EmulatorError("UART0 THR written with its FIFO full: the byte would be lost (14.4.2)")
        self.tx.append(value & 0xFF)
        self.thre_pending = False  # a THR write clears the THRE interrupt (14.4.5)
        self._shift(self.clock.now_ns)

    def _read_4(self) -> int:
        return self.dlm if self._dlab() else self.ier

    def _write_4(self, value: int) -> None:
        if self._dlab():
            self.dlm = value & 0xFF
            return
        if value & ~7:
            raise EmulatorError(f"U0IER 0x{value:X}: only RBR, THRE and RX line status interrupts are modelled")
        self.ier = value & 7

    def _read_iir(self) -> int:
        source = self._source()
        if source == IIR_THRE:
            self.thre_pending = False  # reading IIR clears a THRE interrupt it reports (14.4.5)
        fifo = 0xC0 if self.fifo_on else 0
        return fifo | (1 if source is None else source << 1)

    def _write_fcr(self, value: int) -> None:
        if value & 0x08:
            raise EmulatorError("U0FCR DMA mode: not modelled")
        self.fifo_on = bool(value & 1)
        if value & 2:
            self.rx.clear()
        if value & 4:
            self.tx.clear()
        self.trigger = TRIGGER[(value >> 6) & 3]

    def _write_lcr(self, value: int) -> None:
        if value & 0x70:
            raise EmulatorError(f"U0LCR 0x{value:X}: parity selection and break are not modelled")
        self.lcr = value & 0xFF

    def _read_lsr(self) -> int:
        self.update()
        value = (LSR_RDR if self.rx else 0) | (LSR_OE if self.overrun else 0)
        if not self.tx:
            value |= LSR_THRE
            if self.tx_byte is None:
                value |= LSR_TEMT
        self.overrun = False  # reading LSR clears OE and the RX line status interrupt (14.4.9)
        return value

    def _write_fdr(self, value: int) -> None:
        mul, add = (value >> 4) & 0xF, value & 0xF
        if mul == 0 or add >= mul:
            raise EmulatorError(f"U0FDR 0x{value:02X}: MULVAL must be 1-15 and DIVADDVAL below it (14.4.12)")
        if add and 256 * self.dlm + self.dll < 3:
            raise EmulatorError("U0FDR with a fraction and a divisor below 3 (14.4.12)")
        self.fdr = value & 0xFF
