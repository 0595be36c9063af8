/* startup.c: bare-metal start-up for the omni-toolbox PIL firmware (Cortex-M, any core).
 *
 * Part of omni_toolbox.firmware (package data). The reset handler enables the FPU
 * when the build uses one (before any floating-point instruction can run), copies
 * .data from flash to RAM, zeroes .bss, runs main() and leaves QEMU through
 * semihosting with main's status. Every fault also leaves QEMU, with status 1.
 */
#include <stdint.h>

#include "semihost.h"

extern uint32_t __data_load[], __data_start[], __data_end[], __bss_start[], __bss_end[];
extern uint32_t __stack_top[];
int main(void);

void pil_reset_handler(void) __attribute__((noreturn));
void pil_fault_handler(void) __attribute__((noreturn));

void pil_reset_handler(void) {
#if defined(__ARM_FP)
  /* CPACR: full access to CP10 and CP11 (the FPU), then synchronise. */
  *(volatile uint32_t *) 0xE000ED88u |= 0xFu << 20;
  __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
  {
    const uint32_t *from = __data_load;
    uint32_t *to = __data_start;
    while (to < __data_end) *to++ = *from++;
  }
  {
    uint32_t *to = __bss_start;
    while (to < __bss_end) *to++ = 0u;
  }
  pil_exit(main());
}

void pil_fault_handler(void) {
  pil_write0("pil: processor fault\n");
  pil_exit(1);
}

typedef void (*pil_vector)(void);

/* The first 16 entries of the vector table: initial SP, reset, NMI, faults. */
__attribute__((section(".vectors"), used)) const pil_vector pil_vectors[16] = {
    (pil_vector) (uintptr_t) __stack_top,
    pil_reset_handler,
    pil_fault_handler,
    pil_fault_handler,
    pil_fault_handler,
    pil_fault_handler,
    pil_fault_handler,
    0,
    0,
    0,
    0,
    pil_fault_handler,
    pil_fault_handler,
    0,
    pil_fault_handler,
    pil_fault_handler,
};
