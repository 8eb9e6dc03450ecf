/*
 * The LPC1768's I2C1 as an hs_i2c_bus_t: a polled master state machine (UM10360 chapter 19) on the mbed's
 * p9 (SDA1, P0.0) and p10 (SCL1, P0.1) at 400 kHz, with a timeout on every wait and bus recovery.
 *
 * Every wait for the SI flag gives up after I2C_WAIT_US (TIMER0 runs at 1 MHz). A timeout, a bus error or a
 * lost arbitration ends the transfer and recovers the bus: the pins become GPIO, SCL is clocked up to nine
 * times until the sensor holding SDA low lets go, a STOP is made by hand, and the pins go back to I2C1. So a
 * stuck or absent sensor costs one timeout and a status code, never the main loop.
 */
#include "lpc1768_i2c.h"

#define REG32(addr) (*(volatile uint32_t *)(addr))
#define PCONP REG32(0x400FC0C4u)
#define PCONP_PCI2C1 (1u << 19)
#define PINSEL0 REG32(0x4002C000u)
#define PINMODE_OD0 REG32(0x4002C068u)
#define FIO0DIR REG32(0x2009C000u)
#define FIO0PIN REG32(0x2009C014u)
#define FIO0SET REG32(0x2009C018u)
#define FIO0CLR REG32(0x2009C01Cu)
#define I2C1CONSET REG32(0x4005C000u)
#define I2C1STAT REG32(0x4005C004u)
#define I2C1DAT REG32(0x4005C008u)
#define I2C1SCLH REG32(0x4005C010u)
#define I2C1SCLL REG32(0x4005C014u)
#define I2C1CONCLR REG32(0x4005C018u)
#define T0TC REG32(0x40004008u)

#define CON_AA 0x04u
#define CON_SI 0x08u
#define CON_STO 0x10u
#define CON_STA 0x20u
#define CON_EN 0x40u

#define SDA_BIT (1u << 0) /* P0.0 */
#define SCL_BIT (1u << 1) /* P0.1 */
#define I2C_WAIT_US 2000u  /* a byte takes 25 us at 400 kHz; a sensor may stretch the clock a little */
#define WAIT_POLLS 200000u /* about 8 ms at 96 MHz: the bound that holds even without the timer */
#define PCLK_HZ 24000000u  /* CCLK 96 MHz / 4 (PCLKSEL1 reset value) */
#define BUS_HZ 400000u

/* I2STAT codes (UM10360 tables 399-400) */
#define ST_START 0x08u
#define ST_RESTART 0x10u
#define ST_SLAW_ACK 0x18u
#define ST_SLAW_NACK 0x20u
#define ST_DATA_ACK 0x28u
#define ST_DATA_NACK 0x30u
#define ST_ARB_LOST 0x38u
#define ST_SLAR_ACK 0x40u
#define ST_SLAR_NACK 0x48u
#define ST_RX_ACK 0x50u
#define ST_RX_NACK 0x58u

static void pins_i2c(void)
{
    PINSEL0 = (PINSEL0 & ~0xFu) | 0xFu; /* P0.0 = SDA1, P0.1 = SCL1 (function 3) */
    PINMODE_OD0 |= SDA_BIT | SCL_BIT;   /* open drain: the bus has its pull-ups */
}

static void delay_us(uint32_t us)
{
    const uint32_t start = T0TC;
    while (T0TC - start < us) {
    }
}

void lpc1768_i2c_recover(void)
{
    unsigned i;
    I2C1CONCLR = CON_EN | CON_STA | CON_SI | CON_AA;
    PINSEL0 &= ~0xFu; /* GPIO */
    FIO0DIR |= SCL_BIT;
    FIO0DIR &= ~SDA_BIT;
    for (i = 0; i < 9u && (FIO0PIN & SDA_BIT) == 0u; ++i) { /* clock out the byte the sensor is sending */
        FIO0CLR = SCL_BIT;
        delay_us(5u);
        FIO0SET = SCL_BIT;
        delay_us(5u);
    }
    /* a STOP: SDA low, then high while SCL is high */
    FIO0DIR |= SDA_BIT;
    FIO0CLR = SDA_BIT;
    delay_us(5u);
    FIO0SET = SCL_BIT;
    delay_us(5u);
    FIO0SET = SDA_BIT;
    delay_us(5u);
    FIO0DIR &= ~(SDA_BIT | SCL_BIT);
    pins_i2c();
    I2C1CONSET = CON_EN;
}

void lpc1768_i2c_init(void)
{
    PCONP |= PCONP_PCI2C1;
    I2C1SCLH = PCLK_HZ / BUS_HZ / 2u;
    I2C1SCLL = PCLK_HZ / BUS_HZ / 2u;
    /* A sensor in the middle of a byte when the MCU was reset (the watchdog, a REBOOT: the sensors keep their
     * power) still holds SDA low: free the bus before the first transfer, or that transfer times out and the
     * part is taken for absent (found on the emulated board, tests/emu). Costs nothing on a free bus. */
    lpc1768_i2c_recover(); /* ends with the pins on I2C1 and the interface enabled */
    I2C1CONCLR = CON_STA | CON_SI | CON_AA;
}

/* Wait for SI: the next state, or 0xFF after I2C_WAIT_US (or WAIT_POLLS polls, should TIMER0 not run). */
static uint32_t wait_state(void)
{
    const uint32_t start = T0TC;
    uint32_t polls = 0;
    while ((I2C1CONSET & CON_SI) == 0u) {
        if (T0TC - start > I2C_WAIT_US || ++polls > WAIT_POLLS) {
            return 0xFFu;
        }
    }
    return I2C1STAT & 0xF8u;
}

static hs_i2c_status_t finish(hs_i2c_status_t status)
{
    if (status == HS_I2C_TIMEOUT || status == HS_I2C_BUS_ERROR) {
        lpc1768_i2c_recover();
        return status;
    }
    I2C1CONSET = CON_STO;
    I2C1CONCLR = CON_SI;
    return status;
}

static hs_i2c_status_t failure(uint32_t state)
{
    if (state == 0xFFu) {
        return HS_I2C_TIMEOUT;
    }
    if (state == ST_SLAW_NACK || state == ST_SLAR_NACK) {
        return HS_I2C_NACK_ADDR;
    }
    if (state == ST_DATA_NACK) {
        return HS_I2C_NACK_DATA;
    }
    return HS_I2C_BUS_ERROR; /* 0x00 bus error, 0x38 arbitration lost, anything unexpected */
}

static hs_i2c_status_t start(uint32_t expect)
{
    uint32_t state;
    I2C1CONSET = CON_STA;
    I2C1CONCLR = CON_SI;
    state = wait_state();
    I2C1CONCLR = CON_STA;
    return state == expect ? HS_I2C_OK : failure(state);
}

static hs_i2c_status_t send(uint8_t byte, uint32_t expect)
{
    uint32_t state;
    I2C1DAT = byte;
    I2C1CONCLR = CON_SI;
    state = wait_state();
    return state == expect ? HS_I2C_OK : failure(state);
}

/* START and the address with the write bit: the beginning of both transfers. */
static hs_i2c_status_t begin_write(uint8_t addr)
{
    const hs_i2c_status_t s = start(ST_START);
    return s == HS_I2C_OK ? send((uint8_t)(addr << 1), ST_SLAW_ACK) : s;
}

static hs_i2c_status_t bus_write(void *ctx, uint8_t addr, const uint8_t *data, size_t n)
{
    hs_i2c_status_t s;
    size_t i;
    (void)ctx;
    s = begin_write(addr);
    for (i = 0; s == HS_I2C_OK && i < n; ++i) {
        s = send(data[i], ST_DATA_ACK);
    }
    return finish(s);
}

static hs_i2c_status_t bus_write_read(void *ctx, uint8_t addr, uint8_t reg, uint8_t *dst, size_t n)
{
    hs_i2c_status_t s;
    size_t i;
    (void)ctx;
    s = begin_write(addr);
    if (s == HS_I2C_OK) {
        s = send(reg, ST_DATA_ACK);
    }
    if (s == HS_I2C_OK) {
        s = start(ST_RESTART);
    }
    if (s == HS_I2C_OK) {
        s = send((uint8_t)((addr << 1) | 1u), ST_SLAR_ACK);
    }
    for (i = 0; s == HS_I2C_OK && i < n; ++i) {
        const int last = i + 1u == n;
        uint32_t state;
        if (last) {
            I2C1CONCLR = CON_AA; /* NACK the last byte: the sensor lets go of SDA */
        } else {
            I2C1CONSET = CON_AA;
        }
        I2C1CONCLR = CON_SI;
        state = wait_state();
        if (state != (last ? ST_RX_NACK : ST_RX_ACK)) {
            s = failure(state);
            break;
        }
        dst[i] = (uint8_t)I2C1DAT;
    }
    return finish(s);
}

const hs_i2c_bus_t lpc1768_i2c1 = {bus_write, bus_write_read, 0};
