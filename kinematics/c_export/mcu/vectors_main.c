/* The test-vector runner: the export's solver on the host's test vectors, on the board.

   vectors.h, written by the host (kinematics/c_export/cortex_m.py), includes the export's
   header and defines:
     vreal                         the export's scalar (float for the MCU build)
     V_DOF, V_MAX                  joints; room for solutions per pose
     V_FK, V_IK, V_IK_NEAREST      the export's NAME_fk, NAME_ik, NAME_ik_nearest
     V_POSES, V_TARGETS[V_POSES][16], V_CURRENT[V_POSES][V_DOF]
     V_CONFIGS, V_Q[V_CONFIGS][V_DOF]
   Every result is printed as the hex of its IEEE bits (exact, and no float formatting in
   newlib needed) for the host to compare with its own solver:
     calibration <instructions> <ticks>     a loop of known length, for ticks -> instructions
     ik <i> <count> <ticks> <q...>          count * V_DOF values
     nearest <i> <status> <ticks> <q...>
     fk <i> <ticks> <T...>                  16 values, row-major
     stack <bytes>                          deepest stack below main's, over all calls
     done
   Ticks are SysTick's at the core clock; under QEMU's -icount shift=0 one instruction is one
   nanosecond of virtual time, so ticks count instructions (the calibration says how many). */

#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "vectors.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MASK 0xFFFFFFu /* a 24-bit down-counter */

/* Results kept until every call has run, so that no printf's stack is in the measurement. */
static vreal solutions[V_POSES][V_MAX][V_DOF];
static int counts[V_POSES];
static vreal nearest[V_POSES][V_DOF];
static int statuses[V_POSES];
static vreal frames[V_CONFIGS][16];
static uint32_t ik_ticks[V_POSES], nearest_ticks[V_POSES], fk_ticks[V_CONFIGS];

#define PAINT 0x5AA5C33Cu
#define PAINT_BYTES 16384u /* painted below main's frame: 16x the 1 KiB goal */

static uint32_t ticks_since(uint32_t start)
{
    return (start - SYST_CVR) & SYST_MASK;
}

static void busy_loop(uint32_t n) /* 2 instructions an iteration */
{
    __asm volatile("1: subs %0, %0, #1\n bne 1b\n" : "+r"(n));
}

static __attribute__((noinline)) uintptr_t stack_pointer(void)
{
    uintptr_t sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

/* The region below `top` is painted; the lowest word no longer painted is how deep the
   calls went. The painting function's own frame lies above the region. */
static __attribute__((noinline)) void paint(uintptr_t top)
{
    for (uintptr_t a = top - PAINT_BYTES; a < top; a += 4u)
        *(volatile uint32_t *)a = PAINT;
}

static uint32_t deepest(uintptr_t top)
{
    uintptr_t a = top - PAINT_BYTES;
    while (a < top && *(volatile uint32_t *)a == PAINT)
        a += 4u;
    return (uint32_t)(top - a);
}

static void print_real(vreal x)
{
#if V_REAL_BYTES == 4
    uint32_t bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %08lx", (unsigned long)bits);
#else
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %08lx%08lx", (unsigned long)(bits >> 32), (unsigned long)(bits & 0xFFFFFFFFu));
#endif
}

int main(void)
{
    int i, k, j;
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enabled, core clock, no interrupt */

    uint32_t start = SYST_CVR;
    busy_loop(100000u);
    uint32_t calibration = ticks_since(start);

    /* Below main's frame, with room for main's own calls to the solver. */
    uintptr_t top = stack_pointer() - 64u;
    paint(top);
    for (i = 0; i < V_POSES; i++) {
        start = SYST_CVR;
        counts[i] = V_IK(V_TARGETS[i], solutions[i], V_MAX);
        ik_ticks[i] = ticks_since(start);
        start = SYST_CVR;
        statuses[i] = (int)V_IK_NEAREST(V_TARGETS[i], V_CURRENT[i], nearest[i]);
        nearest_ticks[i] = ticks_since(start);
    }
    for (i = 0; i < V_CONFIGS; i++) {
        start = SYST_CVR;
        V_FK(V_Q[i], frames[i]);
        fk_ticks[i] = ticks_since(start);
    }
    uint32_t stack = deepest(top) + 64u;

    printf("calibration 200000 %lu\n", (unsigned long)calibration);
    for (i = 0; i < V_POSES; i++) {
        printf("ik %d %d %lu", i, counts[i], (unsigned long)ik_ticks[i]);
        for (k = 0; k < counts[i] && k < V_MAX; k++)
            for (j = 0; j < V_DOF; j++)
                print_real(solutions[i][k][j]);
        printf("\nnearest %d %d %lu", i, statuses[i], (unsigned long)nearest_ticks[i]);
        for (j = 0; j < V_DOF; j++)
            print_real(nearest[i][j]);
        printf("\n");
    }
    for (i = 0; i < V_CONFIGS; i++) {
        printf("fk %d %lu", i, (unsigned long)fk_ticks[i]);
        for (j = 0; j < 16; j++)
            print_real(frames[i][j]);
        printf("\n");
    }
    printf("stack %lu\ndone\n", (unsigned long)stack);
    return 0;
}
