/* Minimal bare-metal start-up for the QEMU MPS2 boards (mps2-an500: Cortex-M7, mps2-an386: Cortex-M4F).
 *
 * Vector table at 0x00000000 (linker script mps2.ld), reset handler that enables the FPU (CPACR), copies .data,
 * clears .bss, opens newlib's semihosting stdio (librdimon, --specs=rdimon.specs), takes argv from the
 * semihosting command line (QEMU: -semihosting-config enable=on,arg=prog,arg=...) and ends with the exit status
 * of main through SYS_EXIT_EXTENDED, so that QEMU's own exit status is main's. A fault prints its name and
 * exits with status 70 (no hang under test). With -DUAR_NO_STDIO no newlib stdio is set up (minimal.c: the
 * footprint of the controller alone).
 */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, __stack_top;
extern int main(int argc, char **argv);
#ifndef UAR_NO_STDIO
extern void initialise_monitor_handles(void);
#endif

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)
#define SYS_WRITE0 0x04
#define SYS_GET_CMDLINE 0x15
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026

static uint32_t semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static void semihost_exit(int status)
{
    uint32_t block[2];
    block[0] = ADP_STOPPED_APPLICATION_EXIT;
    block[1] = (uint32_t)status;
    for (;;) {
        semihost(SYS_EXIT_EXTENDED, block);
    }
}

static void fault(const char *what)
{
    semihost(SYS_WRITE0, what);
    semihost_exit(70);
}

void Reset_Handler(void);
void NMI_Handler(void) { fault("FAULT: NMI\n"); }
void HardFault_Handler(void) { fault("FAULT: HardFault\n"); }
void MemManage_Handler(void) { fault("FAULT: MemManage\n"); }
void BusFault_Handler(void) { fault("FAULT: BusFault\n"); }
void UsageFault_Handler(void) { fault("FAULT: UsageFault\n"); }
void Default_Handler(void) { fault("FAULT: unexpected interrupt\n"); }

typedef void (*vector_t)(void);
__attribute__((section(".isr_vector"), used)) const vector_t uar_vectors[16] = {
    (vector_t)(uintptr_t)&__stack_top, Reset_Handler, NMI_Handler, HardFault_Handler, MemManage_Handler,
    BusFault_Handler, UsageFault_Handler, 0, 0, 0, 0, Default_Handler, Default_Handler, 0, Default_Handler,
    Default_Handler,
};

#define MAX_ARGS 8
static char cmdline[256];
static char *argv_buf[MAX_ARGS + 1];

static int get_args(void)
{
    struct { char *buf; uint32_t len; } block = {cmdline, sizeof cmdline - 1};
    int argc = 0;
    char *p = cmdline;
    if (semihost(SYS_GET_CMDLINE, &block) != 0) {
        return 0;
    }
    cmdline[block.len < sizeof cmdline ? block.len : sizeof cmdline - 1] = '\0';
    while (*p && argc < MAX_ARGS) {
        while (*p == ' ') *p++ = '\0';
        if (!*p) break;
        argv_buf[argc++] = p;
        while (*p && *p != ' ') ++p;
    }
    argv_buf[argc] = 0;
    return argc;
}

void Reset_Handler(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    int argc;
    SCB_CPACR |= (0xFu << 20); /* CP10, CP11: full access -- before any floating-point instruction */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    while (dst < &_edata) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;) *dst++ = 0u;
#ifndef UAR_NO_STDIO
    initialise_monitor_handles(); /* newlib's semihosting stdin/stdout/stderr (librdimon) */
#endif
    argc = get_args();
    semihost_exit(main(argc, argv_buf));
}
