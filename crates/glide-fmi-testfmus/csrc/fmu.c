/* The FMI 2.0 / 3.0 C API around one test model (MODEL_FILE), for Glide's FMI tests.
   Build with -DFMI_VERSION=2 or 3, -DMODEL_FILE="models/x.c", optionally -DONCE_PER_PROCESS.
   Co-simulation integrates with classic Runge-Kutta substeps of at most 1e-3 s (shortened to land on time
   events), and locates state events inside a substep by bisection. */
#include <stdlib.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include "model.h"
#include MODEL_FILE
#ifndef MODEL_HAS_TERMINATE
static int model_terminate(Model *m) { (void)m; return 0; }
#endif
#ifndef MODEL_HAS_PROBE
static void model_on_set(Model *m, unsigned vr, double old, double v) { (void)m; (void)vr; (void)old; (void)v; }
static void model_on_repeat(Model *m) { (void)m; }
#endif

#define EXPORT __attribute__((visibility("default")))

typedef struct Instance {
    Model m;
    int me;                 /* model exchange (else co-simulation) */
    int in_event_mode;
    int initialized;
    int terminated;         /* co-simulation: the last step was discarded to terminate */
    int time_set, states_set; /* the last SetTime and SetContinuousStates values, for the probe */
    double last_time, last_x[NX + 1];
    char name[128];
    void *env;
#if FMI_VERSION == 2
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
#else
    void (*log3)(void *, int, const char *, const char *);
#endif
} Instance;

static int live_instances = 0;

static void logf_(Instance *c, int status, const char *fmt, ...) {
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
#if FMI_VERSION == 2
    if (c->logger) c->logger(c->env, c->name, status, status >= 3 ? "logStatusError" : "logAll", "%s", buf);
#else
    if (c->log3) c->log3(c->env, status, status >= 3 ? "logStatusError" : "logEvents", buf);
#endif
}

/* 0 OK, 3 Error: the model's own failure flag. */
static int status_of(Instance *c) {
    if (c->m.failed == 1) {
        c->m.failed = 2;
        logf_(c, 3, "%s", c->m.msg);
        return 3;
    }
    return c->m.failed ? 3 : 0;
}

static int check_vr(Instance *c, unsigned vr, unsigned lo, unsigned hi) {
    if (vr < lo || vr >= hi) {
        logf_(c, 3, "unknown value reference %u", vr);
        return 0;
    }
    return 1;
}

static void deriv(Model *m, const double *x, double *dx) {
    for (int i = 0; i < NX; i++) m->r[SX[i]] = x[i];
    model_eval(m);
    for (int i = 0; i < NX; i++) dx[i] = m->r[DX[i]];
}

static void rk4(Model *m, double h) {
    double x[NX + 1], k1[NX + 1], k2[NX + 1], k3[NX + 1], k4[NX + 1], tmp[NX + 1];
    double t0 = m->time;
    for (int i = 0; i < NX; i++) x[i] = m->r[SX[i]];
    deriv(m, x, k1);
    for (int i = 0; i < NX; i++) tmp[i] = x[i] + 0.5 * h * k1[i];
    m->time = t0 + 0.5 * h;
    deriv(m, tmp, k2);
    for (int i = 0; i < NX; i++) tmp[i] = x[i] + 0.5 * h * k2[i];
    deriv(m, tmp, k3);
    for (int i = 0; i < NX; i++) tmp[i] = x[i] + h * k3[i];
    m->time = t0 + h;
    deriv(m, tmp, k4);
    for (int i = 0; i < NX; i++) m->r[SX[i]] = x[i] + h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    model_eval(m);
}

/* Co-simulation: from m->time to t_end. */
static int cs_step(Instance *c, double t_end) {
    Model *m = &c->m;
    while (m->time < t_end - 1e-12) {
        double h = fmin(1e-3, t_end - m->time);
        if (m->has_next_event && m->next_event > m->time && m->next_event < m->time + h) h = m->next_event - m->time;
        double z0[NZ + 1], z1[NZ + 1];
        model_eval(m);
        model_z(m, z0);
        Model save = *m;
        rk4(m, h);
        model_z(m, z1);
        int crossed = 0;
        for (int i = 0; i < NZ; i++) if ((z0[i] > 0) != (z1[i] > 0)) crossed = 1;
        if (crossed) {
            double lo = 0, hi = h;
            for (int it = 0; it < 60; it++) {
                double mid = 0.5 * (lo + hi);
                *m = save;
                rk4(m, mid);
                model_z(m, z1);
                int c2 = 0;
                for (int i = 0; i < NZ; i++) if ((z0[i] > 0) != (z1[i] > 0)) c2 = 1;
                if (c2) hi = mid; else lo = mid;
            }
            *m = save;
            rk4(m, hi);
        }
        if (crossed || (m->has_next_event && m->time >= m->next_event - 1e-9)) model_event(m);
        if (m->failed) return status_of(c);
    }
    m->time = t_end;
    return status_of(c);
}

static Instance *create(const char *name, int me, void *env) {
#ifdef ONCE_PER_PROCESS
    if (live_instances > 0) return NULL;
#endif
    Instance *c = calloc(1, sizeof(Instance));
    if (!c) return NULL;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->me = me;
    c->env = env;
    model_start(&c->m);
    live_instances++;
    return c;
}

static void destroy(Instance *c) {
    if (c) {
        live_instances--;
        free(c);
    }
}

static int get_real(Instance *c, const unsigned *vr, size_t n, double *v) {
    model_eval(&c->m);
    for (size_t i = 0; i < n; i++) {
        if (!check_vr(c, vr[i], 0, NR)) return 3;
        v[i] = c->m.r[vr[i]];
    }
    return status_of(c);
}

static int set_real(Instance *c, const unsigned *vr, size_t n, const double *v) {
    for (size_t i = 0; i < n; i++) {
        if (!check_vr(c, vr[i], 0, NR)) return 3;
        double old = c->m.r[vr[i]];
        c->m.r[vr[i]] = v[i];
        model_on_set(&c->m, vr[i], old, v[i]);
    }
    return 0;
}

/* SetTime: a repeat of the last SetTime's value is reported to the model (the probe counts them). */
static int set_time(Instance *c, double t) {
    if (c->time_set && c->last_time == t) model_on_repeat(&c->m);
    c->time_set = 1; c->last_time = t;
    c->m.time = t;
    return 0;
}

/* SetContinuousStates, likewise. */
static int set_states(Instance *i, const double *x, size_t n) {
    if (n != NX) { logf_(i, 3, "expected %d states, got %zu", NX, n); return 3; }
    int same = i->states_set;
    for (int k = 0; k < NX; k++) { if (i->last_x[k] != x[k]) same = 0; i->last_x[k] = x[k]; i->m.r[SX[k]] = x[k]; }
    if (same) model_on_repeat(&i->m);
    i->states_set = 1;
    return 0;
}

static int event_update(Instance *c, int *values_changed, int *next_defined, double *next) {
    c->m.states_changed = 0;
    model_eval(&c->m);
    model_event(&c->m);
    *values_changed = c->m.states_changed;
    *next_defined = c->m.has_next_event;
    *next = c->m.next_event;
    return status_of(c);
}

#if FMI_VERSION == 2
/* ------------------------------------------------------------------ FMI 2.0 */
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *env;
} Callbacks2;
typedef struct {
    int newDiscreteStatesNeeded, terminateSimulation, nominalsChanged, valuesChanged, nextEventTimeDefined;
    double nextEventTime;
} EventInfo2;

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT int fmi2SetDebugLogging(void *c, int on, size_t n, const char *const cat[]) { (void)c; (void)on; (void)n; (void)cat; return 0; }

EXPORT void *fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                             const Callbacks2 *cb, int visible, int logging) {
    (void)res; (void)visible; (void)logging;
    if (!cb || strcmp(guid, GUID) != 0) {
        if (cb && cb->logger) cb->logger(cb->env, name, 3, "logStatusError", "wrong GUID %s", guid);
        return NULL;
    }
    Instance *c = create(name, type == 0, cb->env);
    if (c) c->logger = cb->logger;
    else if (cb->logger) cb->logger(cb->env, name, 3, "logStatusError", "only one instance per process");
    return c;
}
EXPORT void fmi2FreeInstance(void *c) { destroy((Instance *)c); }
EXPORT int fmi2SetupExperiment(void *c, int tolDef, double tol, double t0, int stopDef, double stop) {
    Instance *i = c;
    i->m.time = t0;
    i->m.stop_time = stopDef ? stop : NAN;
    i->m.tolerance = tolDef ? tol : NAN;
    return 0;
}
EXPORT int fmi2EnterInitializationMode(void *c) { (void)c; return 0; }
EXPORT int fmi2ExitInitializationMode(void *c) {
    Instance *i = c;
    i->initialized = 1;
    i->in_event_mode = i->me;
    model_eval(&i->m);
    return status_of(i);
}
EXPORT int fmi2Terminate(void *c) { (void)c; return 0; }
EXPORT int fmi2Reset(void *c) { Instance *i = c; model_start(&i->m); return 0; }
EXPORT int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *v) { return get_real(c, vr, n, v); }
EXPORT int fmi2SetReal(void *c, const unsigned *vr, size_t n, const double *v) { return set_real(c, vr, n, v); }
EXPORT int fmi2GetInteger(void *c, const unsigned *vr, size_t n, int *v) {
    Instance *i = c;
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 100, 104)) return 3; v[k] = i->m.iv[vr[k] - 100]; }
    return 0;
}
EXPORT int fmi2SetInteger(void *c, const unsigned *vr, size_t n, const int *v) {
    Instance *i = c;
    if (i->me && i->initialized && !i->in_event_mode) {
        logf_(i, 3, "a discrete input may be set only in event mode or initialisation, not in continuous-time mode");
        return 3;
    }
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 100, 104)) return 3; i->m.iv[vr[k] - 100] = v[k]; }
    return 0;
}
EXPORT int fmi2GetBoolean(void *c, const unsigned *vr, size_t n, int *v) {
    Instance *i = c;
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 200, 204)) return 3; v[k] = i->m.bv[vr[k] - 200]; }
    return 0;
}
EXPORT int fmi2SetBoolean(void *c, const unsigned *vr, size_t n, const int *v) {
    Instance *i = c;
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 200, 204)) return 3; i->m.bv[vr[k] - 200] = v[k] != 0; }
    return 0;
}
EXPORT int fmi2GetString(void *c, const unsigned *vr, size_t n, const char **v) { (void)c; (void)vr; (void)n; (void)v; return 3; }
EXPORT int fmi2SetString(void *c, const unsigned *vr, size_t n, const char *const *v) { (void)c; (void)vr; (void)n; (void)v; return 3; }
/* Model exchange. */
EXPORT int fmi2EnterEventMode(void *c) { ((Instance *)c)->in_event_mode = 1; return 0; }
EXPORT int fmi2NewDiscreteStates(void *c, EventInfo2 *e) {
    int vc, nd; double nt;
    int s = event_update(c, &vc, &nd, &nt);
    e->newDiscreteStatesNeeded = 0;
    e->terminateSimulation = 0;
    e->nominalsChanged = 0;
    e->valuesChanged = vc;
    e->nextEventTimeDefined = nd;
    e->nextEventTime = nt;
    return s;
}
EXPORT int fmi2EnterContinuousTimeMode(void *c) { ((Instance *)c)->in_event_mode = 0; return 0; }
EXPORT int fmi2CompletedIntegratorStep(void *c, int noSet, int *enter, int *term) {
    (void)noSet; *enter = model_step_event(&((Instance *)c)->m); *term = model_terminate(&((Instance *)c)->m); return 0;
}
EXPORT int fmi2SetTime(void *c, double t) { return set_time(c, t); }
EXPORT int fmi2SetContinuousStates(void *c, const double *x, size_t n) { return set_states(c, x, n); }
EXPORT int fmi2GetDerivatives(void *c, double *dx, size_t n) {
    Instance *i = c;
    if (n != NX) { logf_(i, 3, "expected %d derivatives, got %zu", NX, n); return 3; }
    model_eval(&i->m);
    for (int k = 0; k < NX; k++) dx[k] = i->m.r[DX[k]];
    return status_of(i);
}
EXPORT int fmi2GetEventIndicators(void *c, double *z, size_t n) {
    Instance *i = c;
    if (n != NZ) { logf_(i, 3, "expected %d event indicators, got %zu", NZ, n); return 3; }
    model_eval(&i->m);
    model_z(&i->m, z);
    return 0;
}
EXPORT int fmi2GetContinuousStates(void *c, double *x, size_t n) {
    Instance *i = c;
    if (n != NX) return 3;
    for (int k = 0; k < NX; k++) x[k] = i->m.r[SX[k]];
    return 0;
}
EXPORT int fmi2GetNominalsOfContinuousStates(void *c, double *x, size_t n) {
    (void)c; for (size_t k = 0; k < n; k++) x[k] = 1.0; return 0;
}
/* Co-simulation (left out with -DOMIT_DOSTEP, to test a missing symbol). */
#ifndef OMIT_DOSTEP
EXPORT int fmi2DoStep(void *c, double t, double h, int noSet) {
    Instance *i = c;
    (void)noSet;
    if (fabs(i->m.time - t) > 1e-9 * fmax(1.0, fabs(t))) {
        logf_(i, 3, "doStep from t = %g, but the FMU is at t = %g", t, i->m.time);
        return 3;
    }
    if (!isnan(i->m.stop_time) && t + h > i->m.stop_time + 1e-9 * fmax(1.0, fabs(i->m.stop_time))) {
        logf_(i, 3, "doStep to t = %g, past the stop time %g given at initialisation", t + h, i->m.stop_time);
        return 3;
    }
    int s = cs_step(i, t + h);
    /* A termination request: the step is discarded, and fmi2GetBooleanStatus(fmi2Terminated) says why. */
    if (s <= 1 && model_terminate(&i->m)) { i->terminated = 1; return 2; }
    return s;
}
#endif
EXPORT int fmi2CancelStep(void *c) { (void)c; return 3; }
EXPORT int fmi2GetBooleanStatus(void *c, int kind, int *value) {
    Instance *i = c;
    if (kind != 3) return 2;
    *value = i->terminated;
    return 0;
}

#else
/* ------------------------------------------------------------------ FMI 3.0 */
typedef void (*Log3)(void *, int, const char *, const char *);

EXPORT const char *fmi3GetVersion(void) { return "3.0"; }
EXPORT int fmi3SetDebugLogging(void *c, bool on, size_t n, const char *const cat[]) { (void)c; (void)on; (void)n; (void)cat; return 0; }

static void *inst3(const char *name, const char *token, void *env, Log3 log, int me) {
    if (strcmp(token, GUID) != 0) {
        if (log) log(env, 3, "logStatusError", "wrong instantiation token");
        return NULL;
    }
    Instance *c = create(name, me, env);
    if (c) c->log3 = log;
    else if (log) log(env, 3, "logStatusError", "only one instance per process");
    return c;
}
EXPORT void *fmi3InstantiateModelExchange(const char *name, const char *token, const char *res, bool visible,
                                          bool logging, void *env, Log3 log) {
    (void)res; (void)visible; (void)logging;
    return inst3(name, token, env, log, 1);
}
EXPORT void *fmi3InstantiateCoSimulation(const char *name, const char *token, const char *res, bool visible,
                                         bool logging, bool eventMode, bool earlyReturn, const unsigned *req,
                                         size_t nreq, void *env, Log3 log, void *intermediate) {
    (void)res; (void)visible; (void)logging; (void)eventMode; (void)earlyReturn; (void)req; (void)nreq; (void)intermediate;
    return inst3(name, token, env, log, 0);
}
EXPORT void fmi3FreeInstance(void *c) { destroy((Instance *)c); }
EXPORT int fmi3EnterInitializationMode(void *c, bool tolDef, double tol, double t0, bool stopDef, double stop) {
    Instance *i = c;
    i->m.time = t0;
    i->m.stop_time = stopDef ? stop : NAN;
    i->m.tolerance = tolDef ? tol : NAN;
    return 0;
}
EXPORT int fmi3ExitInitializationMode(void *c) {
    Instance *i = c;
    i->initialized = 1;
    i->in_event_mode = i->me;
    model_eval(&i->m);
    return status_of(i);
}
EXPORT int fmi3EnterEventMode(void *c) { ((Instance *)c)->in_event_mode = 1; return 0; }
EXPORT int fmi3Terminate(void *c) { (void)c; return 0; }
EXPORT int fmi3Reset(void *c) { Instance *i = c; model_start(&i->m); return 0; }
EXPORT int fmi3GetFloat64(void *c, const unsigned *vr, size_t n, double *v, size_t nv) {
    (void)nv; return get_real(c, vr, n, v);
}
EXPORT int fmi3SetFloat64(void *c, const unsigned *vr, size_t n, const double *v, size_t nv) {
    (void)nv; return set_real(c, vr, n, v);
}
/* Float32 variables: value references 300 + k are the reals r[k] in single precision. */
EXPORT int fmi3GetFloat32(void *c, const unsigned *vr, size_t n, float *v, size_t nv) {
    Instance *i = c; (void)nv;
    model_eval(&i->m);
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 300, 300 + NR)) return 3; v[k] = (float)i->m.r[vr[k] - 300]; }
    return 0;
}
EXPORT int fmi3SetFloat32(void *c, const unsigned *vr, size_t n, const float *v, size_t nv) {
    Instance *i = c; (void)nv;
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 300, 300 + NR)) return 3; i->m.r[vr[k] - 300] = v[k]; }
    return 0;
}
EXPORT int fmi3GetInt32(void *c, const unsigned *vr, size_t n, int32_t *v, size_t nv) {
    Instance *i = c; (void)nv;
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 100, 104)) return 3; v[k] = i->m.iv[vr[k] - 100]; }
    return 0;
}
EXPORT int fmi3SetInt32(void *c, const unsigned *vr, size_t n, const int32_t *v, size_t nv) {
    Instance *i = c; (void)nv;
    if (i->me && i->initialized && !i->in_event_mode) {
        logf_(i, 3, "a discrete input may be set only in event mode or initialisation, not in continuous-time mode");
        return 3;
    }
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 100, 104)) return 3; i->m.iv[vr[k] - 100] = v[k]; }
    return 0;
}
EXPORT int fmi3GetBoolean(void *c, const unsigned *vr, size_t n, bool *v, size_t nv) {
    Instance *i = c; (void)nv;
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 200, 204)) return 3; v[k] = i->m.bv[vr[k] - 200]; }
    return 0;
}
EXPORT int fmi3SetBoolean(void *c, const unsigned *vr, size_t n, const bool *v, size_t nv) {
    Instance *i = c; (void)nv;
    for (size_t k = 0; k < n; k++) { if (!check_vr(i, vr[k], 200, 204)) return 3; i->m.bv[vr[k] - 200] = v[k]; }
    return 0;
}
EXPORT int fmi3UpdateDiscreteStates(void *c, bool *need, bool *term, bool *nom, bool *val, bool *def, double *next) {
    int vc, nd; double nt;
    int s = event_update(c, &vc, &nd, &nt);
    *need = false; *term = false; *nom = false; *val = vc; *def = nd; *next = nt;
    return s;
}
EXPORT int fmi3EnterContinuousTimeMode(void *c) { ((Instance *)c)->in_event_mode = 0; return 0; }
EXPORT int fmi3CompletedIntegratorStep(void *c, bool noSet, bool *enter, bool *term) {
    (void)noSet; *enter = model_step_event(&((Instance *)c)->m); *term = model_terminate(&((Instance *)c)->m); return 0;
}
EXPORT int fmi3SetTime(void *c, double t) { return set_time(c, t); }
EXPORT int fmi3SetContinuousStates(void *c, const double *x, size_t n) { return set_states(c, x, n); }
EXPORT int fmi3GetContinuousStateDerivatives(void *c, double *dx, size_t n) {
    Instance *i = c;
    if (n != NX) { logf_(i, 3, "expected %d derivatives, got %zu", NX, n); return 3; }
    model_eval(&i->m);
    for (int k = 0; k < NX; k++) dx[k] = i->m.r[DX[k]];
    return status_of(i);
}
EXPORT int fmi3GetEventIndicators(void *c, double *z, size_t n) {
    Instance *i = c;
    if (n != NZ) { logf_(i, 3, "expected %d event indicators, got %zu", NZ, n); return 3; }
    model_eval(&i->m);
    model_z(&i->m, z);
    return 0;
}
EXPORT int fmi3GetContinuousStates(void *c, double *x, size_t n) {
    Instance *i = c;
    if (n != NX) return 3;
    for (int k = 0; k < NX; k++) x[k] = i->m.r[SX[k]];
    return 0;
}
EXPORT int fmi3GetNominalsOfContinuousStates(void *c, double *x, size_t n) {
    (void)c; for (size_t k = 0; k < n; k++) x[k] = 1.0; return 0;
}
#ifndef OMIT_DOSTEP
EXPORT int fmi3DoStep(void *c, double t, double h, bool noSet, bool *ev, bool *term, bool *early, double *last) {
    Instance *i = c;
    (void)noSet;
    *ev = false; *term = false; *early = false;
    if (fabs(i->m.time - t) > 1e-9 * fmax(1.0, fabs(t))) {
        logf_(i, 3, "doStep from t = %g, but the FMU is at t = %g", t, i->m.time);
        return 3;
    }
    if (!isnan(i->m.stop_time) && t + h > i->m.stop_time + 1e-9 * fmax(1.0, fabs(i->m.stop_time))) {
        logf_(i, 3, "doStep to t = %g, past the stop time %g given at initialisation", t + h, i->m.stop_time);
        return 3;
    }
    int s = cs_step(i, t + h);
    *last = i->m.time;
    *term = s <= 1 && model_terminate(&i->m);
    return s;
}
#endif
#endif
