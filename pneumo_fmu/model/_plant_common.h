/*
 * What the compiled twins of the plant (_plantc.c) and of the bench plant (_benchc.c)
 * share: the ISO 6358 flow function f(p_2 / p_1) of pneumo_fmu.model.valve.flow_factor and
 * the end stops and pressure floor of pneumo_fmu.model.plant._project, the same expressions
 * in the same order as the Python definitions (compiled without contraction).
 */
#ifndef PNEUMO_FMU_PLANT_COMMON_H
#define PNEUMO_FMU_PLANT_COMMON_H

#include <math.h>

#define LAMINAR_RATIO 0.999
#define P_FLOOR 1.0 /* plant.P_FLOOR [Pa] */

static double flow_factor(double ratio, double b_cr)
{
    if (ratio <= b_cr)
        return 1.0;
    if (ratio <= LAMINAR_RATIO) {
        double z = (ratio - b_cr) / (1.0 - b_cr);
        return sqrt(1.0 - z * z);
    }
    double z = (LAMINAR_RATIO - b_cr) / (1.0 - b_cr);
    return sqrt(1.0 - z * z) * (1.0 - ratio) / (1.0 - LAMINAR_RATIO);
}

/* the end stops at +-half [m] (the velocity into a stop set to 0) and the pressure floor,
 * in place on the state x (y, v, p_P, p_N, ...) */
static void project(double *x, double half)
{
    double y = x[0];
    if (y > half) {
        x[0] = half;
        if (x[1] > 0.0)
            x[1] = 0.0;
    } else if (y < -half) {
        x[0] = -half;
        if (x[1] < 0.0)
            x[1] = 0.0;
    }
    if (x[2] < P_FLOOR)
        x[2] = P_FLOOR;
    if (x[3] < P_FLOOR)
        x[3] = P_FLOOR;
}

#endif
