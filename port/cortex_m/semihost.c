#include "semihost.h"

enum { SYS_WRITE0 = 0x04, SYS_EXIT = 0x18, SYS_EXIT_EXTENDED = 0x20 };
enum { ADP_Stopped_ApplicationExit = 0x20026 };

static int semihost_call(int op, const void* arg) {
  register int r0 __asm("r0") = op;
  register const void* r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void semihost_write0(const char* s) { semihost_call(SYS_WRITE0, s); }

void semihost_exit(int code) {
  /* SYS_EXIT_EXTENDED passes the exit code on 32-bit ARM. */
  const uint32_t block[2] = {ADP_Stopped_ApplicationExit, (uint32_t)code};
  semihost_call(SYS_EXIT_EXTENDED, block);
  semihost_call(SYS_EXIT, (const void*)(uintptr_t)ADP_Stopped_ApplicationExit);
  for (;;) {
  }
}

void semihost_write_int(long v) {
  char buf[24];
  int n = 0;
  unsigned long u = v < 0 ? (unsigned long)(-v) : (unsigned long)v;
  do {
    buf[n++] = (char)('0' + (char)(u % 10u));
    u /= 10u;
  } while (u != 0u && n < 20);
  char out[24];
  int k = 0;
  if (v < 0) out[k++] = '-';
  while (n > 0) out[k++] = buf[--n];
  out[k] = '\0';
  semihost_write0(out);
}

void semihost_write_float(float v, int decimals) {
  if (v != v) {
    semihost_write0("nan");
    return;
  }
  if (v < 0.0f) {
    semihost_write0("-");
    v = -v;
  }
  float scale = 1.0f;
  for (int i = 0; i < decimals; ++i) scale *= 10.0f;
  const unsigned long whole = (unsigned long)v;
  unsigned long frac = (unsigned long)((v - (float)whole) * scale + 0.5f);
  unsigned long w = whole;
  if ((float)frac >= scale) {
    frac = 0;
    ++w;
  }
  semihost_write_int((long)w);
  if (decimals > 0) {
    char buf[16];
    buf[0] = '.';
    for (int i = decimals; i >= 1; --i) {
      buf[i] = (char)('0' + (char)(frac % 10u));
      frac /= 10u;
    }
    buf[decimals + 1] = '\0';
    semihost_write0(buf);
  }
}
