"""docs/emulator.md lists every register the emulated LPC1768 models, as the models themselves list them."""

from __future__ import annotations

from hilstation.emu.lpc1768.registers import markdown_table, modelled
from tests.conftest import ROOT


def test_the_docs_list_the_models_registers_as_printed() -> None:
    text = (ROOT / "docs" / "emulator.md").read_text()
    begin, end = "<!-- registers: begin -->\n", "<!-- registers: end -->"
    listed = text[text.index(begin) + len(begin) : text.index(end)]
    assert listed == markdown_table(), "docs/emulator.md: paste `python -m hilstation.emu.lpc1768.registers` again"


def test_every_register_has_a_manual_reference_and_the_issues_registers_are_there() -> None:
    names = {name for block in modelled() for _, name, ref in block.listing() if ref.startswith(("UM10360", "ARMv7-M"))}
    assert len(names) == sum(len(block.registers) for block in modelled())
    wanted = {
        "CLKSRCSEL", "PLL0CON", "PLL0CFG", "PLL0STAT", "PLL0FEED", "CCLKCFG", "PCLKSEL0", "PCLKSEL1", "PCONP",
        "FLASHCFG", "U0RBR/THR/DLL", "U0DLM/IER", "U0IIR/FCR", "U0LCR", "U0LSR", "U0FDR", "U0TER", "I2C1CONSET",
        "I2C1CONCLR", "I2C1STAT", "I2C1DAT", "I2C1ADR0", "I2C1SCLH", "I2C1SCLL", "T0TCR", "T0TC", "T0PR", "T0PC",
        "T0MCR", "T0MR0", "T0IR", "WDMOD", "WDTC", "WDFEED", "WDTV",
    }  # fmt: skip
    assert wanted <= names, wanted - names
