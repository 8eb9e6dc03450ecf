/* ARM semihosting calls (BKPT 0xAB, operation in r0, parameter block in r1); see semihost.h. */
#include "semihost.h"

#include <string.h>

#define SYS_OPEN 0x01u
#define SYS_WRITE0 0x04u
#define SYS_READ 0x06u
#define SYS_SEEK 0x0Au
#define SYS_FLEN 0x0Cu
#define SYS_GET_CMDLINE 0x15u
#define SYS_EXIT 0x18u
#define OPEN_MODE_RB 1u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u
#define ADP_STOPPED_RUNTIME_ERROR 0x20023u

static int32_t call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm("r0") = op;
    register const void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return (int32_t)r0;
}

int semihost_cmdline(char *buf, size_t size)
{
    uint32_t block[2];
    if (size < 2u) {
        return 0;
    }
    block[0] = (uint32_t)(uintptr_t)buf;
    block[1] = (uint32_t)(size - 1u);
    if (call(SYS_GET_CMDLINE, block) != 0) {
        buf[0] = '\0';
        return 0;
    }
    buf[block[1] < size - 1u ? block[1] : size - 1u] = '\0';
    return 1;
}

int32_t semihost_open_read(const char *path)
{
    uint32_t block[3];
    block[0] = (uint32_t)(uintptr_t)path;
    block[1] = OPEN_MODE_RB;
    block[2] = (uint32_t)strlen(path);
    return call(SYS_OPEN, block);
}

int32_t semihost_read(int32_t handle, void *buf, size_t len)
{
    uint32_t block[3];
    int32_t left;
    block[0] = (uint32_t)handle;
    block[1] = (uint32_t)(uintptr_t)buf;
    block[2] = (uint32_t)len;
    left = call(SYS_READ, block); /* the bytes NOT read */
    if (left < 0 || (uint32_t)left > len) {
        return -1;
    }
    return (int32_t)(len - (uint32_t)left);
}

int32_t semihost_seek(int32_t handle, uint32_t pos)
{
    uint32_t block[2];
    block[0] = (uint32_t)handle;
    block[1] = pos;
    return call(SYS_SEEK, block);
}

int32_t semihost_flen(int32_t handle)
{
    uint32_t block[1];
    block[0] = (uint32_t)handle;
    return call(SYS_FLEN, block);
}

void semihost_write0(const char *text)
{
    (void)call(SYS_WRITE0, text);
}

void semihost_exit(uint32_t status)
{
    /* AArch32: r1 is the reason itself; QEMU exits 0 for ApplicationExit and 1 for any other reason */
    uint32_t reason = status == 0u ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUNTIME_ERROR;
    (void)call(SYS_EXIT, (const void *)(uintptr_t)reason);
    for (;;) {
    }
}
