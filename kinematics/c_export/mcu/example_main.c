/* An MCU project's use of the export: the leg's foot follows a circle, one IK call a
   control step.

   The two generated files are the whole solver:
       python main.py export-c --robot config/robots/leg.yaml --out src --precision float
   gives src/leg.h and src/leg.c; compile leg.c with the project's other sources (it needs
   only <math.h>: link libm) and include leg.h where the joints are commanded. No heap, no
   writable globals: the calls are reentrant (an interrupt handler and the main loop may
   both solve).

   Each step asks for the in-range solution nearest the joints' present values
   (leg_ik_nearest: the project's weighted nearest rule), checks its status, and would
   command the joints; here it prints them in millidegrees and the foot's error from its
   target in micrometres (integers: no float printf needed), as FK on the board sees it.
   Exits 0 when every step reached its target. */

#include <math.h>
#include <stdio.h>

#include "leg.h"

#define STEPS 48
#define RADIUS_M 0.03f
#define PI_F 3.14159265f
#define MDEG_PER_RAD 57295.7795f

int main(void)
{
    /* The joints' present values [rad] (the leg file's home pose). */
    float q[leg_DOF] = {0.0f, 0.6f, -1.2f};
    float start[16], target[16], reached[16];
    float worst_um = 0.0f;
    int step, j, failed = 0;

    leg_fk(q, start); /* the foot's circle is centred where it stands */
    for (j = 0; j < 16; j++)
        target[j] = start[j];
    for (step = 0; step <= STEPS; step++) {
        float angle = 2.0f * PI_F * (float)step / (float)STEPS;
        float next[leg_DOF];
        target[3] = start[3] + RADIUS_M * (cosf(angle) - 1.0f); /* x forward [m] */
        target[11] = start[11] + RADIUS_M * sinf(angle);        /* z up [m] */
        int status = leg_ik_nearest(target, q, next);
        if (status != leg_OK && status != leg_NEAR_SINGULAR) {
            printf("step %d: %s: %s\n", step, leg_status_name(status), leg_status_text(status));
            failed = 1;
            continue; /* a controller would hold the joints where they are */
        }
        leg_fk(next, reached);
        float error_um = 1e6f * sqrtf((reached[3] - target[3]) * (reached[3] - target[3])
                                      + (reached[7] - target[7]) * (reached[7] - target[7])
                                      + (reached[11] - target[11]) * (reached[11] - target[11]));
        worst_um = fmaxf(worst_um, error_um);
        printf("step %d %s", step, leg_status_name(status));
        for (j = 0; j < leg_DOF; j++) {
            q[j] = next[j]; /* here the joints would be commanded */
            printf(" %ld", lroundf(next[j] * MDEG_PER_RAD));
        }
        printf(" %ld\n", lroundf(error_um));
    }
    printf("worst error %ld um\n", lroundf(worst_um));
    return failed;
}
