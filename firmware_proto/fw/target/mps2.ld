/* QEMU mps2-an385: the LPC1768's limits on purpose, so sizes and behaviour carry over. Code and constants
 * in SSRAM1 from 0 up to 0xE000 (the LPC1768's flash below its parameter sectors), the two parameter slots
 * at 0xE000 and 0xF000 (mps2_hal.c), 32 KiB of RAM at 0x20000000 (SSRAM2). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 0xE000
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 32K
}
_estack = ORIGIN(RAM) + LENGTH(RAM) - 32; /* as on the LPC1768 */
INCLUDE cm3_sections.ld
