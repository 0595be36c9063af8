/* semihost.h: the few ARM semihosting calls the PIL firmware needs (bkpt 0xab).
 *
 * Part of omni_toolbox.firmware (package data). QEMU serves them with
 * -semihosting-config enable=on,target=native: files are opened relative to
 * QEMU's working directory. No newlib stdio, so no heap and little RAM (the
 * microbit has 16 KB).
 */
#ifndef PIL_SEMIHOST_H
#define PIL_SEMIHOST_H

#include <stdint.h>

static inline int pil_semihost(int op, const void *arg) {
  register int r0 __asm__("r0") = op;
  register const void *r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

static inline void pil_write0(const char *text) { (void) pil_semihost(0x04, text); }

static inline void pil_exit(int status) __attribute__((noreturn));
static inline void pil_exit(int status) {
  /* SYS_EXIT: ADP_Stopped_ApplicationExit (QEMU exit 0), else RunTimeErrorUnknown (1). */
  (void) pil_semihost(0x18, (const void *) (uintptr_t) (status == 0 ? 0x20026u : 0x20023u));
  for (;;) {
  }
}

/* mode 1 = "rb", 5 = "wb". Returns a handle, or -1. */
static inline int pil_open(const char *name, int mode) {
  uint32_t length = 0;
  uint32_t block[3];
  while (name[length] != '\0') ++length;
  block[0] = (uint32_t) (uintptr_t) name;
  block[1] = (uint32_t) mode;
  block[2] = length;
  return pil_semihost(0x01, block);
}

static inline void pil_close(int handle) {
  uint32_t block[1];
  block[0] = (uint32_t) handle;
  (void) pil_semihost(0x02, block);
}

/* Bytes transferred. */
static inline uint32_t pil_read(int handle, void *data, uint32_t bytes) {
  uint32_t block[3];
  block[0] = (uint32_t) handle;
  block[1] = (uint32_t) (uintptr_t) data;
  block[2] = bytes;
  return bytes - (uint32_t) pil_semihost(0x06, block);
}

static inline uint32_t pil_write(int handle, const void *data, uint32_t bytes) {
  uint32_t block[3];
  block[0] = (uint32_t) handle;
  block[1] = (uint32_t) (uintptr_t) data;
  block[2] = bytes;
  return bytes - (uint32_t) pil_semihost(0x05, block);
}

#endif /* PIL_SEMIHOST_H */
