/* A bouncing ball: h' = v, v' = -g; when h reaches 0 falling, v := -e v (a state event). Boolean output
   `contact` is true at the last bounce's instant and after the ball comes to rest. */
#define NX 2
#define NZ 1
static const int SX[] = {0, 2};
static const int DX[] = {1, 3};
enum { H = 0, DER_H = 1, V = 2, DER_V = 3, G = 4, E = 5 };
static void model_start(Model *m) { m->r[H] = 1.0; m->r[V] = 0.0; m->r[G] = 9.81; m->r[E] = 0.7; }
static void model_eval(Model *m) {
    m->r[DER_H] = m->r[V];
    m->r[DER_V] = -m->r[G];
}
static void model_z(Model *m, double *z) { z[0] = m->r[H]; }
static void model_event(Model *m) {
    if (m->r[H] <= 1e-9 && m->r[V] < 0.0) {
        /* h stays where the event was located (within the solver's tolerance of 0). */
        m->r[V] = -m->r[E] * m->r[V];
        m->states_changed = 1;
        m->bv[0] = 1;
    }
}
static int model_step_event(Model *m) { (void)m; return 0; }
