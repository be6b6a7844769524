/* Direct feedthrough: y = k u depends on u; z = c depends on nothing. */
#define NX 0
#define NZ 0
static const int SX[] = {-1};
static const int DX[] = {-1};
enum { U = 0, Y = 1, K = 2, Z = 3, C = 4 };
static void model_start(Model *m) { m->r[U] = 0.0; m->r[K] = 2.0; m->r[C] = 3.0; }
static void model_eval(Model *m) { m->r[Y] = m->r[K] * m->r[U]; m->r[Z] = m->r[C]; }
static void model_z(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m) { (void)m; }
static int model_step_event(Model *m) { (void)m; return 0; }
