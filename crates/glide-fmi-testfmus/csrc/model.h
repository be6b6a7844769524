/* The test models' common state, for the FMI 2 and FMI 3 wrappers in fmu.c. */
#ifndef GLIDE_TEST_MODEL_H
#define GLIDE_TEST_MODEL_H
#include <math.h>
#include <string.h>
#include <stdio.h>

#define NR 16

typedef struct Model {
    double r[NR];   /* reals, by value reference 0..NR-1 */
    int iv[4];      /* integers, value references 100.. */
    int bv[4];      /* booleans, value references 200.. */
    double time;
    double next_event;
    int has_next_event;
    int states_changed;
    int failed;
    char msg[256];
    /* What the importer passed at initialisation: the stop time and the tolerance (NaN: not defined). */
    double stop_time, tolerance;
} Model;

#endif
