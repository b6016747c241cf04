/* ARM semihosting (bkpt 0xAB): console output and exit code under QEMU
 * (-semihosting-config enable=on,target=native). On a board without a
 * debugger attached, a bkpt halts the core: build images without
 * semihosting for real hardware (docs/porting.md). */
#pragma once
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

void semihost_write0(const char* s);
void semihost_exit(int code) __attribute__((noreturn));
/* Prints a float with a fixed number of decimals (no printf, no heap). */
void semihost_write_float(float v, int decimals);
void semihost_write_int(long v);

#ifdef __cplusplus
}
#endif
