/* Start-up for a Cortex-M on QEMU's mps2-an386 board, linked with newlib's semihosting
   (--specs=rdimon.specs -nostartfiles: newlib's own _start hung on this board).

   reset_handler: enables the FPU (a float build's first VFP instruction would fault
   otherwise), copies .data from code memory, zeroes .bss, opens newlib's semihosting
   handles (stdout reaches QEMU's console), runs main and exits with its status.
   A fault prints one line and stops QEMU with an error instead of hanging the test
   until its timeout. */

#include <stdint.h>
#include <stdlib.h>

extern uint32_t _estack, _sidata, _sdata, _edata, _sbss, _ebss;
extern void initialise_monitor_handles(void);
extern int main(void);

void reset_handler(void);
void start_c(void);
void fault_handler(void);

/* newlib's exit() calls these with -nostartfiles; the harness has nothing to run */
void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

/* Before any C runs, which might already use the FPU: CPACR (0xE000ED88) bits 20-23 give
   full access to CP10 and CP11; dsb/isb so that the next instruction sees it. The M0 has
   no FPU and no CPACR. */
__attribute__((naked)) void reset_handler(void)
{
#if defined(__ARM_FP)
    __asm volatile(
        "ldr r0, =0xE000ED88\n"
        "ldr r1, [r0]\n"
        "orr r1, r1, #(0xF << 20)\n"
        "str r1, [r0]\n"
        "dsb\n"
        "isb\n");
#endif
    __asm volatile("b start_c\n");
}

void start_c(void)
{
    uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;)
        *dst++ = *src++;
    for (uint32_t *dst = &_sbss; dst < &_ebss;)
        *dst++ = 0u;
    initialise_monitor_handles();
    exit(main());
}

/* Semihosting directly (newlib's state is not to be trusted after a fault): SYS_WRITE0
   (0x04) a message, then SYS_EXIT (0x18) with ADP_Stopped_RunTimeErrorUnknown. */
static void semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm("r0") = op;
    register const void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
}

void fault_handler(void)
{
    semihost(0x04u, "FAULT: the core took an exception\n");
    semihost(0x18u, (const void *)0x20023u);
    for (;;) {
    }
}

/* Cortex-M exceptions 1-15 after the initial stack pointer: reset, and faults that stop
   QEMU; SysTick (15) only counts here (its interrupt is not enabled). */
struct vector_table {
    const uint32_t *initial_sp;
    void (*handlers[15])(void);
};

__attribute__((section(".vectors"), used)) static const struct vector_table vectors = {
    &_estack,
    {
        reset_handler,
        fault_handler, /* NMI */
        fault_handler, /* HardFault */
        fault_handler, /* MemManage */
        fault_handler, /* BusFault */
        fault_handler, /* UsageFault */
        0, 0, 0, 0,
        fault_handler, /* SVCall */
        fault_handler, /* DebugMonitor */
        0,
        fault_handler, /* PendSV */
        fault_handler, /* SysTick */
    },
};
