/* The Van der Pol oscillator: x0' = x1, x1' = mu (1 - x0^2) x1 - x0. */
#define NX 2
#define NZ 0
static const int SX[] = {0, 2};
static const int DX[] = {1, 3};
enum { X0 = 0, DER_X0 = 1, X1 = 2, DER_X1 = 3, MU = 4 };
static void model_start(Model *m) { m->r[X0] = 2.0; m->r[X1] = 0.0; m->r[MU] = 1.0; }
static void model_eval(Model *m) {
    m->r[DER_X0] = m->r[X1];
    m->r[DER_X1] = m->r[MU] * (1.0 - m->r[X0] * m->r[X0]) * m->r[X1] - m->r[X0];
}
static void model_z(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m) { (void)m; }
static int model_step_event(Model *m) { (void)m; return 0; }
