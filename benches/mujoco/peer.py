#!/usr/bin/env python3
"""MuJoCo peer of the delta-haptics mechanism (benches/benches/peer.rs).

Reads the scenario written by the Rust side (geometry, inertia, initial
state, holding torques, joint springs, the reference trajectory of the
actuated angles at 1 ms) as JSON, builds the same Delta in MJCF (three
lower links on hinges with the actuator inertia as armature, one equivalent
rod per leg on two hinges about the elbow's x and the rotated y axis, the
platform as a point mass on three slides, the rod ends tied to the platform
by `connect` equality constraints; no contacts), then for each requested
(integrator, timestep) steps it for the scenario's duration and prints one
JSON line: {"integrator", "timestep_s", "max_error_rad", "wall_s", "cpu_s",
"real_time_factor", "real_time_factor_cpu"} (best of `repeats` runs).
The constraint time constant is 2 timesteps (MuJoCo's recommended
minimum, the stiffest stable setting).

Usage: peer.py SCENARIO.json
Exit status 3 when the `mujoco` package is not installed.
"""

import json
import math
import sys
import time

try:
    import mujoco
    import numpy as np
except ImportError as e:  # the caller reports the skip
    print(f"peer.py: cannot import mujoco ({e}); install it with `pip install mujoco`", file=sys.stderr)
    sys.exit(3)


def mjcf(s, timestep, integrator):
    g = s["geometry"]
    i = s["inertia"]
    r_b = g["base_side_m"] * math.sqrt(3) / 6
    r_p = g["platform_side_m"] * math.sqrt(3) / 6
    a1, a2 = g["lower_arm_m"], g["rod_m"]
    legs = []
    sites = []
    eqs = []
    solref = f"{2 * timestep:.9g} 1"
    for leg in range(3):
        alpha = 2 * math.pi * leg / 3
        ca, sa = math.cos(alpha), math.sin(alpha)
        base = (sa * r_b, -ca * r_b, 0.0)  # R_z(α) (0, −r_B, 0)
        plat = (sa * r_p, -ca * r_p, 0.0)
        legs.append(f"""
    <body name="link{leg}" pos="{base[0]:.12g} {base[1]:.12g} 0" euler="0 0 {alpha:.15g}">
      <joint name="theta{leg}" type="hinge" axis="1 0 0" armature="{i['actuator_inertia_kgm2']:.12g}"
             stiffness="{s['spring_nm_per_rad']:.12g}" springref="{s['spring_ref_rad'][leg]:.15g}"/>
      <inertial pos="0 0 {i['lower_link_com_m']:.12g}" mass="{i['lower_link_mass_kg']:.12g}"
                diaginertia="{i['lower_link_inertia_x_kgm2']:.12g} {i['lower_link_inertia_y_kgm2']:.12g} {i['lower_link_inertia_z_kgm2']:.12g}"/>
      <body name="rod{leg}" pos="0 0 {a1:.12g}">
        <joint name="phi{leg}" type="hinge" axis="1 0 0"/>
        <joint name="psi{leg}" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 {i['rod_com_m']:.12g}" mass="{2 * i['rod_mass_kg']:.12g}"
                  diaginertia="{2 * i['rod_inertia_x_kgm2']:.12g} {2 * i['rod_inertia_y_kgm2']:.12g} {2 * i['rod_inertia_z_kgm2']:.12g}"/>
        <site name="rod_end{leg}" pos="0 0 {a2:.12g}"/>
      </body>
    </body>""")
        sites.append(f'<site name="plat{leg}" pos="{plat[0]:.12g} {plat[1]:.12g} 0"/>')
        eqs.append(f'<connect site1="rod_end{leg}" site2="plat{leg}" solref="{solref}"/>')
    return f"""
<mujoco model="delta-haptics">
  <compiler angle="radian"/>
  <option timestep="{timestep:.12g}" gravity="0 0 {-s['gravity_m_per_s2']:.12g}" integrator="{integrator}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="platform">
      <joint name="px" type="slide" axis="1 0 0"/>
      <joint name="py" type="slide" axis="0 1 0"/>
      <joint name="pz" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{i['platform_mass_kg']:.12g}" diaginertia="1e-7 1e-7 1e-7"/>
      {' '.join(sites)}
    </body>{''.join(legs)}
  </worldbody>
  <equality>
    {' '.join(eqs)}
  </equality>
</mujoco>"""


def run(s, timestep, integrator, repeats):
    model = mujoco.MjModel.from_xml_string(mjcf(s, timestep, integrator))
    data = mujoco.MjData(model)
    names = [f"theta{k}" for k in range(3)]
    adr = [model.jnt_qposadr[model.joint(n).id] for n in names]
    dof = [model.jnt_dofadr[model.joint(n).id] for n in names]

    def reset():
        mujoco.mj_resetData(model, data)
        for name, q in s["initial_qpos"].items():
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = q
        for name, v in s["initial_qvel"].items():
            data.qvel[model.jnt_dofadr[model.joint(name).id]] = v
        for k in range(3):
            data.qfrc_applied[dof[k]] = s["hold_torque_nm"][k]
        mujoco.mj_forward(model, data)

    sample_dt = s["sample_dt_s"]
    per_sample = round(sample_dt / timestep)
    if abs(per_sample * timestep - sample_dt) > 1e-12:
        raise SystemExit(f"timestep {timestep} does not divide the sample period {sample_dt}")
    reference = np.array(s["reference_theta_rad"])
    best_wall, best_cpu, err = math.inf, math.inf, 0.0
    for _ in range(repeats):
        reset()
        got = np.empty_like(reference)
        got[0] = data.qpos[adr]
        w0, c0 = time.perf_counter(), time.process_time()
        for k in range(1, len(reference)):
            mujoco.mj_step(model, data, nstep=per_sample)
            got[k] = data.qpos[adr]
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
        e = np.abs(got - reference).max()
        err = e if np.isfinite(e) else math.inf
    duration = sample_dt * (len(reference) - 1)
    return {
        "integrator": integrator,
        "timestep_s": timestep,
        "max_error_rad": err,
        "wall_s": best_wall,
        "cpu_s": best_cpu,
        "real_time_factor": duration / best_wall,
        "real_time_factor_cpu": duration / best_cpu if best_cpu > 0 else None,
    }


def main():
    if len(sys.argv) != 2:
        raise SystemExit("usage: peer.py SCENARIO.json")
    with open(sys.argv[1]) as f:
        s = json.load(f)
    print(json.dumps({"mujoco_version": mujoco.__version__}), flush=True)
    for integrator, timestep in s["runs"]:
        try:
            print(json.dumps(run(s, timestep, integrator, s["repeats"])), flush=True)
        except Exception as e:  # a diverging setting is a result, not a crash
            print(json.dumps({"integrator": integrator, "timestep_s": timestep, "error": str(e)}), flush=True)


if __name__ == "__main__":
    main()
