/*
 * ARM semihosting (the "Semihosting for AArch32 and AArch64" specification), as QEMU serves it with
 * -semihosting-config enable=on,target=native: the emulated board reads its sensor records from a host
 * file and prints its load figures. Only the mps2 build uses it: on a real board without a debugger the
 * BKPT instruction would fault.
 */
#ifndef HS_SEMIHOST_H
#define HS_SEMIHOST_H

#include <stddef.h>
#include <stdint.h>

/* The command line QEMU was given (semihosting-config arg=...), NUL-terminated; false if none. */
int semihost_cmdline(char *buf, size_t size);

/* Opens a host file for binary reading; a handle, or -1. */
int32_t semihost_open_read(const char *path);

/* Reads up to len bytes; returns how many were read (0 at the end of the file, -1 on an error). */
int32_t semihost_read(int32_t handle, void *buf, size_t len);

/* Moves to byte offset pos; 0 on success. */
int32_t semihost_seek(int32_t handle, uint32_t pos);

/* The file's length in bytes, or -1. */
int32_t semihost_flen(int32_t handle);

/* Writes a NUL-terminated string to QEMU's standard output. */
void semihost_write0(const char *text);

/* Ends the emulation: QEMU exits 0 for status 0, else 1. */
__attribute__((noreturn)) void semihost_exit(uint32_t status);

#endif /* HS_SEMIHOST_H */
