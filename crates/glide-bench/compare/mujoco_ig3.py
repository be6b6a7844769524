# MuJoCo reference for the `ig3_10s_rk4_1ms` benchmark: the same Isoglide3 mechanism, step and integrator.
#
# Optional and outside the Rust build (no test or command of the project needs Python). Reproduce with:
#
#   python3 -m venv /tmp/mjenv && /tmp/mjenv/bin/pip install mujoco==4.0.1 numpy
#   /tmp/mjenv/bin/python crates/glide-bench/compare/mujoco_ig3.py [diagrams/mechanisms/isoglide3.mech.ron]
#
# The script converts the mechanism file (as `glide ig3 mech` writes it: frames without rotation, revolute
# and prismatic joints with their assembled values) to MJCF: the bodies at the assembled configuration, the
# tree by a breadth-first walk from the ground in file order, and each joint that would close a loop as two
# `connect` equalities 5 cm either side of its axis point (MuJoCo's usual hinge closure: six rows for five
# constraints). The sliders get the benchmark's spring-damper about home (400 N/m, 40 N·s/m) as joint
# stiffness and damping, and motors for the forces. Contacts are off.
#
# It times 10 s at a 1 ms step, 15 runs each, fastest and median:
#   - `mj_step(nstep=10000)` in C with the static forces (the robot held at home), for RK4, Euler and
#     implicitfast;
#   - a Python loop that sets the benchmark's 20 N, 0.5 Hz sines on the static forces before every RK4
#     step (the same motion as the Glide benchmark), and the same loop without `mj_step`, so the Python
#     overhead can be taken off;
# and prints the largest constraint violation at the end (MuJoCo's constraints are soft).
import re
import sys
import time

import mujoco
import numpy as np

path = sys.argv[1] if len(sys.argv) > 1 else "diagrams/mechanisms/isoglide3.mech.ron"
text = open(path).read()
NUM = r"[-+0-9.eE]+"


def vec(s):
    return np.array([float(x) for x in re.findall(NUM, s)])


def frames_of(block):
    out = {}
    for m in re.finditer(r'"(\w+)": Frame\(\s*origin: \(([^)]*)\),\s*rpy: \(([^)]*)\)', block):
        assert np.all(vec(m.group(3)) == 0), "frames with a rotation are not converted"
        out[m.group(1)] = vec(m.group(2))
    return out


ground_block = text[text.index("ground:"):text.index("bodies:")]
frames = {"ground": frames_of(ground_block)}
bodies = {}
body_text = text[text.index("bodies:"):text.index("joints:")]
for m in re.finditer(r"Body\((.*?)\n        \),", body_text, re.S):
    b = m.group(1)
    name = re.search(r'name: "(\w+)"', b).group(1)
    inertia = re.search(r"inertia: (Diagonal|Matrix)\((.*?)\),\n", b, re.S)
    iv = vec(inertia.group(2))
    diag = iv if inertia.group(1) == "Diagonal" else iv[[0, 4, 8]]
    if inertia.group(1) == "Matrix":
        assert np.all(iv[[1, 2, 3, 5, 6, 7]] == 0), "only diagonal inertias are converted"
    bodies[name] = dict(mass=float(re.search(r"mass: (" + NUM + ")", b).group(1)),
                        com=vec(re.search(r"com: \(([^)]*)\)", b).group(1)), diag=diag)
    frames[name] = frames_of(b)
joints = []
for m in re.finditer(r"Joint\((.*?)\n        \),", text[text.index("joints:"):], re.S):
    j = m.group(1)
    get = lambda key: re.search(key + r': ([^,\n]+)', j).group(1).strip('"')
    init = re.search(r"initial: Some\((" + NUM + r")\)", j)
    joints.append(dict(name=get("name"), kind=get("type"), parent=get("parent"), child=get("child"),
                       axis=vec(re.search(r"axis: \(([^)]*)\)", j).group(1)),
                       q=float(init.group(1)) if init else 0.0, actuation=get("actuation")))


def frame_point(ref):
    body, _, frame = ref.partition(".")
    return body, (frames[body][frame] if frame else np.zeros(3))


def rot(axis, q):
    a = axis / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(q) * k + (1 - np.cos(q)) * k @ k


# Breadth-first tree from the ground, in file order; poses at the assembled configuration.
pose = {"ground": (np.eye(3), np.zeros(3))}
tree, closures, children = [], [], {}
pending = list(joints)
while pending:
    progress = False
    for j in list(pending):
        pb, pf = frame_point(j["parent"])
        cb, cf = frame_point(j["child"])
        if pb in pose and cb in pose:
            closures.append(j)
        elif pb in pose:
            rp, op = pose[pb]
            point = op + rp @ pf
            if j["kind"] == "Revolute":
                rc = rp @ rot(j["axis"], j["q"])
            else:
                rc, point = rp, point + rp @ j["axis"] * j["q"]
            pose[cb] = (rc, point - rc @ cf)
            tree.append(j)
            children.setdefault(pb, []).append(j)
        else:
            continue
        pending.remove(j)
        progress = True
    assert progress, "a body is not connected to the ground"


def quat(r):
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, r.flatten())
    return " ".join("%.17g" % x for x in q)


def fmt(v):
    return " ".join("%.17g" % x for x in v)


def body_xml(j, indent):
    pb, _ = frame_point(j["parent"])
    cb, cf = frame_point(j["child"])
    (rp, op), (rc, oc) = pose[pb], pose[cb]
    b = bodies[cb]
    kind = "hinge" if j["kind"] == "Revolute" else "slide"
    extra = ' stiffness="400" damping="40"' if j["actuation"] == "Force" else ""
    inner = "".join(body_xml(k, indent + "  ") for k in children.get(cb, []))
    return (f'{indent}<body name="{cb}" pos="{fmt(rp.T @ (oc - op))}" quat="{quat(rp.T @ rc)}">\n'
            f'{indent}  <joint name="{j["name"]}" type="{kind}" axis="{fmt(j["axis"])}" pos="{fmt(cf)}"{extra}/>\n'
            f'{indent}  <inertial pos="{fmt(b["com"])}" mass="{b["mass"]}" diaginertia="{fmt(b["diag"])}"/>\n'
            f"{inner}{indent}</body>\n")


eq = ""
for j in closures:
    assert j["kind"] == "Revolute", "only revolute loop closures are converted"
    pb, pf = frame_point(j["parent"])
    cb, _ = frame_point(j["child"])
    a = j["axis"] / np.linalg.norm(j["axis"])
    for s in (0.05, -0.05):
        eq += f'  <connect body1="{pb}" body2="{cb}" anchor="{fmt(pf + s * a)}"/>\n'
actuated = [j["name"] for j in tree if j["actuation"] == "Force"]
xml = f"""<mujoco model="isoglide3">
<option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"><flag contact="disable"/></option>
<worldbody>
{"".join(body_xml(j, "") for j in children["ground"])}</worldbody>
<equality>
{eq}</equality>
<actuator>{"".join(f'<motor joint="{n}"/>' for n in actuated)}</actuator>
</mujoco>"""

# The benchmark's static slider forces (`glide_bench::IG3_MOTION`'s sine bias) and its drive.
bias = np.array([0.5437582576711963, -7.862518814273431, 74.2274163085558])
phase = np.array([0.0, np.pi / 2, 0.7])


def timed(f, runs=15):
    ts = sorted(f() for _ in range(runs))
    return f"fastest {ts[0] * 1e3:.1f} ms, median {ts[runs // 2] * 1e3:.1f} ms"


print(f"mujoco {mujoco.__version__}; {len(tree)} tree joints, {len(closures)} closed by connect pairs")
for integrator in ("RK4", "Euler", "implicitfast"):
    m = mujoco.MjModel.from_xml_string(xml.replace('integrator="RK4"', f'integrator="{integrator}"'))
    d = mujoco.MjData(m)

    def held():
        mujoco.mj_resetData(m, d)
        d.ctrl[:] = bias
        t = time.perf_counter()
        mujoco.mj_step(m, d, nstep=10000)
        return time.perf_counter() - t

    print(f"{integrator}, static forces, C loop: {timed(held)}; "
          f"largest constraint violation after 10 s {np.abs(d.efc_pos[:d.nefc]).max():.2e} m")

m = mujoco.MjModel.from_xml_string(xml)
d = mujoco.MjData(m)


def moving(step=True):
    mujoco.mj_resetData(m, d)
    t = time.perf_counter()
    for i in range(10000):
        d.ctrl[:] = bias + 20.0 * np.sin(np.pi * (i * 1e-3) + phase)
        if step:
            mujoco.mj_step(m, d)
    return time.perf_counter() - t


print(f"RK4, the benchmark's sine drive, Python loop: {timed(moving)}; "
      f"largest constraint violation after 10 s {np.abs(d.efc_pos[:d.nefc]).max():.2e} m")
print(f"the same Python loop without mj_step: {timed(lambda: moving(False))}")
