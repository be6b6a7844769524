/* A probe of how an importer drives an FMU: the first-order system T x' = k mode u - x, y = x, with an
   integer input mode (value reference 100, start 1) that a model-exchange FMU accepts only in event mode
   or initialisation (as the standard says and strict FMUs enforce), and whose outputs
   count the calls it received: param_writes (values written to its parameters k and T), input_writes
   (values written to its input u) and repeats (SetTime or SetContinuousStates repeating the values the
   last such call set, or SetReal writing u its own value again), and stop_time and tolerance are what the
   importer passed at initialisation (-1: not given). */
#define NX 1
#define NZ 0
static const int SX[] = {0};
static const int DX[] = {1};
enum { X = 0, DER_X = 1, U = 2, K = 3, T = 4, Y = 5, PARAM_WRITES = 6, INPUT_WRITES = 7, REPEATS = 8,
       STOP_TIME = 9, TOLERANCE = 10 };
#define MODEL_HAS_PROBE
static void model_start(Model *m) {
    m->r[X] = 0.0; m->r[U] = 1.0; m->r[K] = 1.0; m->r[T] = 0.5;
    m->r[PARAM_WRITES] = 0.0; m->r[INPUT_WRITES] = 0.0; m->r[REPEATS] = 0.0; m->iv[0] = 1;
}
static void model_eval(Model *m) {
    m->r[DER_X] = (m->r[K] * m->iv[0] * m->r[U] - m->r[X]) / m->r[T];
    m->r[Y] = m->r[X];
    m->r[STOP_TIME] = isnan(m->stop_time) ? -1.0 : m->stop_time;
    m->r[TOLERANCE] = isnan(m->tolerance) ? -1.0 : m->tolerance;
}
static void model_z(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m) { (void)m; }
static int model_step_event(Model *m) { (void)m; return 0; }
/* A value written to real vr (old: its value before). */
static void model_on_set(Model *m, unsigned vr, double old, double v) {
    if (vr == K || vr == T) m->r[PARAM_WRITES] += 1.0;
    if (vr == U) { m->r[INPUT_WRITES] += 1.0; if (old == v) m->r[REPEATS] += 1.0; }
}
/* A SetTime or SetContinuousStates call that repeats the last one's values. */
static void model_on_repeat(Model *m) { m->r[REPEATS] += 1.0; }
