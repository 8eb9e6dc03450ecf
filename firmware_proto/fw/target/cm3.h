/*
 * The Cortex-M3 core as both targets use it (ARMv7-M architecture reference manual): NVIC enable/disable,
 * PRIMASK, WFI and the system reset request. Peripherals are each board's own (lpc1768_*.c, mps2_*.c).
 */
#ifndef HS_CM3_H
#define HS_CM3_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(addr))

#define NVIC_ISER0 REG32(0xE000E100u) /* write 1: enable IRQ n */
#define NVIC_ICER0 REG32(0xE000E180u) /* write 1: disable IRQ n */
#define SCB_AIRCR REG32(0xE000ED0Cu)
#define AIRCR_SYSRESET 0x05FA0004u /* VECTKEY | SYSRESETREQ */

static inline void cm3_irq_enable(unsigned irq)
{
    NVIC_ISER0 = 1u << irq;
}

static inline void cm3_irq_disable(unsigned irq)
{
    NVIC_ICER0 = 1u << irq;
    __asm volatile("dsb\n\tisb" ::: "memory"); /* the IRQ is masked once this returns */
}

/* PRIMASK: with interrupts masked WFI still wakes on a pending one, which then runs at cm3_irq_on. */
static inline void cm3_irq_off(void)
{
    __asm volatile("cpsid i" ::: "memory");
}

static inline void cm3_irq_on(void)
{
    __asm volatile("cpsie i" ::: "memory");
}

static inline void cm3_wfi(void)
{
    __asm volatile("dsb\n\twfi" ::: "memory");
}

/* This boot's DEVICE_INFO.boot_id, as hs_hal_boot_id gave it (cm3_boot_id.c); does not count a new one. */
uint32_t cm3_boot_id(void);

/* Requests a system reset; does not return. */
__attribute__((noreturn)) static inline void cm3_system_reset(void)
{
    __asm volatile("dsb" ::: "memory");
    SCB_AIRCR = AIRCR_SYSRESET;
    __asm volatile("dsb" ::: "memory");
    for (;;) {
    }
}

#endif /* HS_CM3_H */
