/* A stair: y steps up by 1 at t = 1, 2, 3, ... (time events); `count` is the same as an Integer. */
#define NX 0
#define NZ 0
static const int SX[] = {-1};
static const int DX[] = {-1};
enum { Y = 0 };
static void model_start(Model *m) { m->r[Y] = 0.0; m->iv[0] = 0; m->next_event = 1.0; m->has_next_event = 1; }
static void model_eval(Model *m) { (void)m; }
static void model_z(Model *m, double *z) { (void)m; (void)z; }
static void model_event(Model *m) {
    if (m->time >= m->next_event - 1e-9) {
        m->r[Y] += 1.0;
        m->iv[0] += 1;
        m->next_event += 1.0;
    }
}
static int model_step_event(Model *m) { (void)m; return 0; }
