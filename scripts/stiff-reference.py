"""The stiff test set (HIRES, ROBER, VDPOL, VDPOL6, OREGO, as crates/glide-bench/src/stiff.rs states them) under
SciPy's BDF and Radau and SUNDIALS CVODE (BDF, through scikit-sundae): for each problem, solver and
relative tolerance, the significant correct digits against the published solution, the work and the
fastest wall time of five runs, as CSV with the columns of Glide's `stiff_set` example.

SciPy and CVODE form their Jacobians by finite differences, as Glide does, and the derivative
evaluations are counted as Glide counts them, one per state evaluated: SciPy's nfev counts the one
vectorised call that forms a Jacobian's n columns as one evaluation, so n - 1 per Jacobian are added;
scikit-sundae's nfev leaves out CVODE's difference-quotient Jacobians altogether, so n per Jacobian are
added.
"""
import math
import time

import numpy as np
from scipy.integrate import solve_ivp
from sksundae.cvode import CVODE


def hires(t, y):
    return np.array([
        -1.71 * y[0] + 0.43 * y[1] + 8.32 * y[2] + 0.0007,
        1.71 * y[0] - 8.75 * y[1],
        -10.03 * y[2] + 0.43 * y[3] + 0.035 * y[4],
        8.32 * y[1] + 1.71 * y[2] - 1.12 * y[3],
        -1.745 * y[4] + 0.43 * y[5] + 0.43 * y[6],
        -280.0 * y[5] * y[7] + 0.69 * y[3] + 1.71 * y[4] - 0.43 * y[5] + 0.69 * y[6],
        280.0 * y[5] * y[7] - 1.81 * y[6],
        -280.0 * y[5] * y[7] + 1.81 * y[6],
    ])


def rober(t, y):
    a, b, c = 0.04 * y[0], 1e4 * y[1] * y[2], 3e7 * y[1] * y[1]
    return np.array([-a + b, a - b - c, c])


def vdpol(t, y):
    return np.array([y[1], ((1.0 - y[0] * y[0]) * y[1] - y[0]) / 1e-6])


def vdpol6(t, y):
    return np.array([y[1], ((1.0 - y[0] * y[0]) * y[1] - y[0]) / 1e-12])


def orego(t, y):
    return np.array([
        77.27 * (y[1] + y[0] * (1.0 - 8.375e-6 * y[0] - y[1])),
        (y[2] - (1.0 + y[0]) * y[1]) / 77.27,
        0.161 * (y[0] - y[2]),
    ])


# name, f, y0, t_end, reference (published), atol per rtol: as in crates/glide-bench/src/stiff.rs.
PROBLEMS = [
    ("HIRES", hires, [1.0, 0, 0, 0, 0, 0, 0, 0.0057], 321.8122,
     [0.7371312573325668e-3, 0.1442485726316185e-3, 0.5888729740967575e-4, 0.1175651343283149e-2,
      0.2386356198831331e-2, 0.6238968252742796e-2, 0.2849998395185769e-2, 0.2850001604814231e-2], 1e-4),
    ("ROBER", rober, [1.0, 0.0, 0.0], 40.0,
     [0.7158270687193941, 0.9185534764557338e-5, 0.2841637457458413], 1e-6),
    ("VDPOL", vdpol, [2.0, 0.0], 2.0, [0.1706167732170483e1, -0.8928097010247975], 1.0),
    # No published solution: SciPy Radau with the analytic Jacobian at rtol = atol = 1e-11 (stiff.rs says so).
    ("VDPOL6", vdpol6, [2.0, -2.0 / 3.0 + 10.0 / 81.0 * 1e-12], 2.0, [1.7055462175352019, -0.8934763625467175], 1.0),
    ("OREGO", orego, [1.0, 2.0, 3.0], 360.0,
     [0.1000814870318523e1, 0.1228178521549917e4, 0.1320554942846706e3], 1.0),
]


def scd(y, ref):
    worst = max(abs((a - b) / b) for a, b in zip(y, ref))
    return -math.log10(worst) if worst > 0 else float("inf")


def scipy_run(method, f, y0, t_end, rtol, atol):
    r = solve_ivp(f, (0.0, t_end), y0, method=method, rtol=rtol, atol=atol)
    n = len(y0)
    return r.success, r.y[:, -1], len(r.t) - 1, r.nfev + (n - 1) * r.njev, r.njev, r.nlu


def cvode_run(f, y0, t_end, rtol, atol):
    def rhs(t, y, yp):
        yp[:] = f(t, y)
    s = CVODE(rhs, method="BDF", rtol=rtol, atol=atol)
    r = s.solve([0.0, t_end], np.array(y0, dtype=float))
    n = len(y0)
    # Steps: every internal step is an output with a two-point span; LU count is not reported ("").
    return r.success, r.y[-1], len(r.t) - 1, r.nfev + n * r.njev, r.njev, ""


def main():
    print("problem,solver,rtol,scd,steps,rhs_evals,jacobians,lu_factorizations,wall_ms")
    for name, f, y0, t_end, ref, atol_per in PROBLEMS:
        for solver in ["scipy-BDF", "scipy-Radau", "cvode-BDF"]:
            for rtol in [1e-4, 1e-6, 1e-8]:
                atol = rtol * atol_per
                best, out = float("inf"), None
                for _ in range(5):
                    start = time.perf_counter()
                    if solver.startswith("scipy"):
                        out = scipy_run(solver.split("-")[1], f, y0, t_end, rtol, atol)
                    else:
                        out = cvode_run(f, y0, t_end, rtol, atol)
                    best = min(best, time.perf_counter() - start)
                ok, y, steps, nfev, njev, nlu = out
                r = f"1e{round(math.log10(rtol))}"  # as Glide writes it
                if not ok:
                    print(f"{name},{solver},{r},failed,,,,,")
                    continue
                print(f"{name},{solver},{r},{scd(y, ref):.2f},{steps},{nfev},{njev},{nlu},{best * 1e3:.4f}")


if __name__ == "__main__":
    main()
