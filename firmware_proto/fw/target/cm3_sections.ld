/* Sections of both Cortex-M3 images (lpc1768.ld, mps2.ld), which give MEMORY and _estack. */
ENTRY(Reset_Handler)

SECTIONS
{
    .text : {
        KEEP(*(.isr_vector))
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    _sidata = LOADADDR(.data);
    .data : {
        _sdata = .;
        *(.data*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH
    /* kept across resets: neither copied nor cleared by Reset_Handler (cm3_boot_id.c) */
    .noinit (NOLOAD) : {
        *(.noinit*)
        . = ALIGN(4);
    } > RAM
    .bss (NOLOAD) : {
        _sbss = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM
}
