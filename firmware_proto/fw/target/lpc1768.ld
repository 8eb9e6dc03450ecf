/* LPC1768: 512 KiB flash at 0, 32 KiB local SRAM at 0x10000000. Code stays below 0xE000: sectors 14
 * and 15 (0xE000-0xFFFF, 4 KiB each) are the parameter slots (fw/target/lpc1768_hal.c). The rest of
 * the flash above 0x10000 is free for a bigger application. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 0xE000
    RAM (rwx)  : ORIGIN = 0x10000000, LENGTH = 32K
}
/* the IAP ROM routines use the top 32 bytes of RAM (UM10360 32.3.2.7): the stack starts below them */
_estack = ORIGIN(RAM) + LENGTH(RAM) - 32;
INCLUDE cm3_sections.ld
