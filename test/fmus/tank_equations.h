/*
 * The test tank's equations, shared by its FMI 2.0 (tank.c) and FMI 3.0
 * (tank3.c) binaries: Klee & Allen's tank with linear outflow and no rim,
 *
 *   A dH/dt = F1 - H / R,   outflow F0 = H / R,   spill = 0,
 *
 * written as the built-in `tank` model computes them, so that both give the
 * same doubles.
 */

#ifndef TANK_EQUATIONS_H
#define TANK_EQUATIONS_H

#include <math.h>
#include <string.h>

/* Value references, as in tank.xml and tank3.xml. */
enum { LEVEL, DER_LEVEL, INFLOW, OUTFLOW, SPILL, AREA, RESISTANCE, INITIAL_LEVEL, N_REALS };

static void tank_defaults(double r[N_REALS])
{
    memset(r, 0, N_REALS * sizeof r[0]);
    r[AREA] = 0.9290304;
    r[RESISTANCE] = 1291.669;
    r[INITIAL_LEVEL] = 1.2192;
    r[LEVEL] = r[INITIAL_LEVEL];
}

static int tank_settable(unsigned vr)
{
    return vr < N_REALS && vr != DER_LEVEL && vr != OUTFLOW && vr != SPILL;
}

static void tank_compute(double r[N_REALS])
{
    double level = fmax(r[LEVEL], 0.0);
    double outflow = level / r[RESISTANCE];
    r[OUTFLOW] = outflow;
    r[DER_LEVEL] = (r[INFLOW] - outflow) / r[AREA];
    r[SPILL] = 0.0;
}

/* Partial derivative of one unknown with respect to one known. */
static double tank_partial(const double r[N_REALS], unsigned unknown, unsigned known)
{
    double wet = r[LEVEL] > 0.0 ? 1.0 : 0.0;
    if (unknown == DER_LEVEL && known == LEVEL)
        return -wet / (r[AREA] * r[RESISTANCE]);
    if (unknown == DER_LEVEL && known == INFLOW)
        return 1.0 / r[AREA];
    if (unknown == OUTFLOW && known == LEVEL)
        return wet / r[RESISTANCE];
    if (unknown == LEVEL && known == LEVEL)
        return 1.0;
    return 0.0;
}

/* Exact solution of the linear tank over a step h with the inflow held. */
static void tank_exact_step(double r[N_REALS], double h)
{
    double tau = r[AREA] * r[RESISTANCE];
    double steady = r[RESISTANCE] * r[INFLOW];
    r[LEVEL] = steady + (r[LEVEL] - steady) * exp(-h / tau);
    tank_compute(r);
}

#endif
