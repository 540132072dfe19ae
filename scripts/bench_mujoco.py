#!/usr/bin/env python3
"""MuJoCo reference for `simbench bench --what sim`: the bare physics step of the same
two-arm rig (no controller, no contact), to compare our bilateral tick with.

The rig is built from the files simbench simulates: the arm's chain, inertias and joint
limits from assets/touch.urdf, the rotor inertias (armature) and the arms' places from
assets/touch-sim.toml, at a 1 ms step, both arms at the task pose. The joints' friction
is a torque simbench computes in its tick, so the bare step gets none. One call of
`mj_step` per millisecond, timed over many steps inside MuJoCo (`nstep`), so Python's
call overhead is not counted:

    pip install mujoco
    python3 scripts/bench_mujoco.py --steps 20000 --reps 3 [--json]

`simbench bench --what all` runs it when MuJoCo imports and reports our tick beside it.
"""
import argparse
import os
import time
import tomllib
import xml.etree.ElementTree as ET

import mujoco

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def floats(text, n=3):
    v = [float(x) for x in (text or "").split()]
    return v + [0.0] * (n - len(v))


def arm_xml(urdf, prefix, base, armature, damping, frictionloss):
    # damping and frictionloss: MuJoCo's own joint friction (0 for the bare step)
    """One arm as nested MJCF bodies (the URDF's revolute chain from its root link)."""
    links = {l.get("name"): l for l in urdf.findall("link")}
    joints = {j.find("parent").get("link"): j for j in urdf.findall("joint")}
    children = {j.find("child").get("link") for j in urdf.findall("joint")}
    root = next(name for name in links if name not in children)

    def inertial(link):
        i = link.find("inertial")
        pos = floats(i.find("origin").get("xyz") if i.find("origin") is not None else "")
        m = float(i.find("mass").get("value"))
        t = i.find("inertia")
        full = [float(t.get(k)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]
        return '<inertial pos="{} {} {}" mass="{}" fullinertia="{}"/>'.format(
            *pos, m, " ".join(map(str, full)))

    xml, closing, name, k = [], [], root, 0
    xml.append(f'<body name="{prefix}{root}" pos="{base[0]} {base[1]} {base[2]}">')
    closing.append("</body>")
    while name in joints:
        j = joints[name]
        child = j.find("child").get("link")
        o = j.find("origin")
        pos = floats(o.get("xyz") if o is not None else "")
        rpy = floats(o.get("rpy") if o is not None else "")
        axis = floats(j.find("axis").get("xyz"))
        lim = j.find("limit")
        xml.append(f'<body name="{prefix}{child}" pos="{pos[0]} {pos[1]} {pos[2]}" '
                   f'euler="{rpy[0]} {rpy[1]} {rpy[2]}">')
        xml.append(inertial(links[child]))
        xml.append(f'<joint name="{prefix}{j.get("name")}" type="hinge" axis="{axis[0]} {axis[1]} {axis[2]}" '
                   f'limited="true" range="{lim.get("lower")} {lim.get("upper")}" '
                   f'armature="{armature[k]}" damping="{damping[k]}" frictionloss="{frictionloss[k]}"/>')
        closing.append("</body>")
        name, k = child, k + 1
    return "\n".join(xml + closing[::-1])


def model():
    sim = tomllib.load(open(os.path.join(ROOT, "assets", "touch-sim.toml"), "rb"))
    urdf = ET.parse(os.path.join(ROOT, "assets", sim["urdf"])).getroot()
    armature = sim["motor"]["rotor_inertia_kg_m2"]
    # simbench applies the joints' friction as a torque it computes each tick (the
    # bilateral tick's cost includes it); MuJoCo's bare step gets none
    zero = [0.0] * len(armature)
    layout = sim["layout"]
    arms = [
        arm_xml(urdf, "master_", layout["master_base_m"], armature, zero, zero),
        arm_xml(urdf, "slave_", layout["slave_base_m"], armature, zero, zero),
    ]
    xml = f"""<mujoco model="two touch arms">
  <compiler angle="radian" eulerseq="XYZ"/>
  <option timestep="0.001" gravity="0 0 -9.81"/>
  <worldbody>
{arms[0]}
{arms[1]}
  </worldbody>
</mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    a = ap.parse_args()
    m = model()
    d = mujoco.MjData(m)
    # both arms at the task pose: theta = (0, 0.2, 0.76), the elbow joint relative
    d.qpos[:] = [0.0, 0.2, 0.56] * 2
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, nstep=1000)  # warm up
    per_step = []
    for _ in range(max(1, a.reps)):
        t = time.perf_counter()
        mujoco.mj_step(m, d, nstep=a.steps)
        per_step.append((time.perf_counter() - t) / a.steps * 1e6)
    if a.json:
        import json
        print(json.dumps({"mujoco": mujoco.__version__, "nv": int(m.nv), "steps": a.steps,
                          "best_us": min(per_step), "median_us": sorted(per_step)[len(per_step) // 2]}))
        return
    print(f"mujoco {mujoco.__version__}: bare mj_step of the two-arm rig ({m.nv} hinge joints, 1 ms step), "
          f"{a.steps} steps x {len(per_step)}: best {min(per_step):.2f} us, "
          f"median {sorted(per_step)[len(per_step) // 2]:.2f} us per step")


if __name__ == "__main__":
    main()
