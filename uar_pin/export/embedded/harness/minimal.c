/* The controller alone on a bare-metal target: what a flight controller links (the library, libm's sin, cos,
 * tan and fmod, memcpy/memset, this start-up), without stdio or the trace. Built by the embedded test for its
 * flash/RAM figures and run under QEMU: a hover tick loop whose exit status is the OR of the fault bits. */
#include "uar_ctrl.h"

static uar_ctrl_t ctx;

int main(int argc, char **argv)
{
    static const uar_real y0[UAR_CTRL_NY] = {0, 0, 1, 0, 0, 0, 0, 0};
    uar_real r[UAR_CTRL_NR] = {0}, thrust[UAR_CTRL_NTHRUST], torque[UAR_CTRL_NTORQUE];
    unsigned status;
    int k;
    (void)argc;
    (void)argv;
    r[2] = 1;
    status = uar_ctrl_init(&ctx, y0);
    for (k = 0; k < 20; ++k) {
        status |= uar_ctrl_step(&ctx, y0, r, 1, (uar_real)UAR_CTRL_DT, thrust, torque, 0);
    }
    return (int)(status & UAR_CTRL_FAULT_MASK) | (thrust[0] > 0 ? 0 : 64);
}
