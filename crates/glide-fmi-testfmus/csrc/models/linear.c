/* A linear first-order system: T x' = k u - x, y = x. A parameter step_event_at asks for a step event that
   resets x to 0. A parameter fail_at makes the FMU return an error
   from the first derivative or step evaluated at t >= fail_at (to test error handling). A parameter
   terminate_at makes it ask to terminate the simulation at the first step ending at t >= terminate_at. */
#define NX 1
#define NZ 0
static const int SX[] = {0};
static const int DX[] = {1};
enum { X = 0, DER_X = 1, U = 2, K = 3, T = 4, Y = 5, FAIL_AT = 6, STEP_EVENT_AT = 7, STEP_EVENT_DONE = 8,
       TERMINATE_AT = 9 };
#define MODEL_HAS_TERMINATE
static int model_terminate(Model *m) { return m->time >= m->r[TERMINATE_AT] - 1e-12; }
static void model_start(Model *m) {
    m->r[X] = 0.0; m->r[U] = 1.0; m->r[K] = 1.0; m->r[T] = 0.5; m->r[FAIL_AT] = 1e300;
    m->r[STEP_EVENT_AT] = 1e300; m->r[STEP_EVENT_DONE] = 0.0; m->r[TERMINATE_AT] = 1e300;
}
static void model_eval(Model *m) {
    m->r[DER_X] = (m->r[K] * m->r[U] - m->r[X]) / m->r[T];
    m->r[Y] = m->r[X];
    if (m->time >= m->r[FAIL_AT] && !m->failed) {
        m->failed = 1;
        snprintf(m->msg, sizeof m->msg, "failing on purpose at t = %g (fail_at)", m->time);
    }
}
static void model_z(Model *m, double *z) { (void)m; (void)z; }
/* A step event (from CompletedIntegratorStep) at the first accepted step at or after step_event_at: the
   event resets the state x to 0. */
static int model_step_event(Model *m) { return m->time >= m->r[STEP_EVENT_AT] && m->r[STEP_EVENT_DONE] == 0.0; }
static void model_event(Model *m) {
    if (model_step_event(m)) {
        m->r[X] = 0.0;
        m->r[STEP_EVENT_DONE] = 1.0;
        m->states_changed = 1;
    }
}
