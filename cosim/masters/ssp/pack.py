"""Packing a scenario's walk into an SSP for the SSP masters (cosim.masters.ssp).

ssp_parameter_sets() computes the SSV values (it places the robot in the plant to read its
start pose back); build_ssp() writes them with the FMUs through the SSP writer
(cosim.build.ssp.pack_ssp); write_ssp() packs the FMUs of the FMU folder after checking that
the scenario's robot is the one QuadrupedPlant.fmu bundles.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cosim.build.ensure import ensure
from cosim.build.ssp import COORDINATION_COMPONENT, LEG_COMPONENT, PLANT_COMPONENT, pack_ssp
from cosim.plant import terrain
from cosim.plant.engines import plant_class
from cosim.robot import DEFAULT_URDF
from cosim.robot.design import non_defaults
from cosim.scenario.model import Scenario, ScenarioError
from lc_core import LegController
from lc_core.coordination import Coordination
from lc_core.interface import COORDINATION_LEG_INPUTS, COORDINATION_LEG_OUTPUTS, LEGS
from lc_core.interface import LEG_INPUTS as CONTROLLER_INPUTS


def ssp_parameter_sets(scenario: Scenario | None = None, urdf: str | Path | None = None,
                       coordinated: bool = False) -> dict[str, dict[str, Any]]:
    """{component: {variable: value}}: the scenario's values for the SSP's five components
    (coordinated: six, with the coordination's rule values, `enabled` true, and as start
    values of its inputs the controllers' initial stance and phase; the controllers then get
    its initial outputs as start values of their omega_mod, chi_mod).

    The controllers get their parameters and, as start values of their inputs, the robot
    placed in the start pose (joint angles as PyBullet reads them back, at rest, f_n = 0),
    which is not what the plant outputs in Initialization Mode when it settles (the settled
    robot's): a master without an exchange in Initialization Mode (fmpy-ssp in Jacobi) reads
    the first step's torques from these (docs/ssp-and-masters.md, Initialization).  The plant
    gets the step, sub-steps, sensor, start pose and the settling: the PD hold law of the
    native master's settle phase, i.e. the controllers' gains and their initial references
    (computed here with lc_core: the controllers' start, a function of their parameters)."""
    if scenario is None:
        scenario = Scenario.load(None, (), urdf)
    robot = scenario.robot_spec
    pl, c = scenario.plant, scenario.controller
    # the plant's settle law has one set of gains: per-leg gains would settle differently than native
    if any((cl.Kp, cl.Kd) != (c.Kp, c.Kd) for cl in scenario.controllers.values()):
        raise ScenarioError("the SSP's plant settles with one set of gains Kp, Kd for the four legs: "
                            "per-leg controller.LEG.Kp / Kd need the native master")
    theta0 = scenario.start_pose()      # as every master places the robot
    engine = plant_class(scenario.sim.engine)     # the engine of the plant FMU packed
    with engine(urdf=robot.urdf, comm_step=scenario.comm_step, terrain=scenario.terrain_values) as plant:
        plant.reset(theta0)
        read = plant.read_legs()
    sets: dict[str, dict[str, Any]] = {}
    plant_set: dict[str, Any] = {"comm_step": scenario.comm_step, "substeps": pl.substeps,
                 "filter_tau": pl.filter_tau, "release_floor": pl.release_floor,
                 "base_height": 0.0, "settle": scenario.sim.settle}
    plant_set.update(terrain_and_payload(scenario))
    for j in range(3):
        plant_set[f"settle_Kp[{j + 1}]"] = c.Kp[j]
        plant_set[f"settle_Kd[{j + 1}]"] = c.Kd[j]
    for leg in LEGS:
        params = scenario.controller_params(leg)
        th, dth, fn = read[leg]
        core = LegController(params)
        core.set_inputs(f_n=fn, theta=th, dtheta=dth)
        core.reset(0.0)
        comp = dict(params)
        comp.update(zip(CONTROLLER_INPUTS, (fn, *th, *dth)))
        sets[LEG_COMPONENT.format(leg)] = comp
        for j in range(3):
            plant_set[f"{leg}.theta_start[{j + 1}]"] = float(theta0[leg][j])
            plant_set[f"{leg}.settle_theta_ref[{j + 1}]"] = float(core.theta_ref[j])
            plant_set[f"{leg}.settle_dtheta_ref[{j + 1}]"] = float(core.dtheta_ref[j])
    sets[PLANT_COMPONENT] = plant_set
    if coordinated:
        sets[COORDINATION_COMPONENT] = coordination_set(scenario, sets)
    for comp in sets.values():
        for k, v in comp.items():
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"SSP parameter {k} = {v!r} is not finite")
    return sets


def terrain_and_payload(scenario: Scenario) -> dict[str, Any]:
    """The plant's terrain and payload parameters where they differ from the defaults (the
    default SSP stays what it was); the plant FMU's names (fmu_src/QuadrupedPlant)."""
    t = scenario.terrain
    out: dict[str, Any] = {}
    if t.kind != "flat" or t.friction != terrain.DEFAULTS["friction"]:
        out["terrain.kind"] = terrain.FMU_KINDS.index(t.kind)
        out["terrain.down"] = t.direction == "down"
        out["terrain.angle"] = math.radians(t.angle_deg)
        out.update({f"terrain.{name}": float(getattr(t, name)) for name, _, _ in terrain.FMU_REALS})
        out.update({f"terrain.{name}": int(getattr(t, name)) for name, _ in terrain.FMU_INTEGERS})
    p = scenario.payload
    if p.mass > 0.0:
        out["payload.mass"], out["payload.time"] = p.mass, p.time
        out.update({f"payload.position[{j + 1}]": float(p.position[j]) for j in range(3)})
    return out


def coordination_set(scenario: Scenario, sets: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The coordination's SSV values; adds the controllers' omega_mod/chi_mod start values."""
    params = {**scenario.coordination_params(), "enabled": True}
    legs = {leg: sets[LEG_COMPONENT.format(leg)] for leg in LEGS}
    # the controllers' outputs at initialization: stance_start, phi_start
    stance = {leg: bool(legs[leg]["stance_start"]) for leg in LEGS}
    phi = {leg: float(legs[leg]["phi_start"]) for leg in LEGS}
    core = Coordination(params)
    core.set_inputs(stance=stance, phi=phi)
    for out, by_leg in zip(COORDINATION_LEG_OUTPUTS, core.outputs()):
        for leg in LEGS:
            legs[leg][out] = by_leg[leg]
    stance_in, phi_in = COORDINATION_LEG_INPUTS
    return {**params, **{f"{leg}.{stance_in}": stance[leg] for leg in LEGS},
            **{f"{leg}.{phi_in}": phi[leg] for leg in LEGS}}


def build_ssp(out_dir: str | Path, scenario: Scenario | None = None, urdf: str | Path | None = None,
              controller_fmu: str | Path | None = None, plant_fmu: str | Path | None = None, name: str | None = None,
              coordinated: bool = False, coordination_fmu: str | Path | None = None) -> Path:
    """Write QuadrupedWalk.ssp for a scenario (default: cosim/scenario/default_scenario.toml) into out_dir;
    coordinated: QuadrupedWalkCoordinated.ssp, the same with the coordination (its `enabled`
    true whatever the scenario's coordination.enabled, its rules' values the scenario's).

    controller_fmu / plant_fmu / coordination_fmu: the FMUs to pack (default: built into
    out_dir first)."""
    if scenario is None:
        scenario = Scenario.load(None, ())
    return pack_ssp(out_dir, scenario, ssp_parameter_sets(scenario, urdf, coordinated), controller_fmu=controller_fmu,
                    plant_fmu=plant_fmu, name=name, coordinated=coordinated, coordination_fmu=coordination_fmu)


def ensure_fmus(log: Callable[..., object] = print, engine: str = "pybullet") -> tuple[Path, Path]:
    """(LegController.fmu, the plant FMU on the engine: QuadrupedPlant.fmu or
    QuadrupedPlantMuJoCo.fmu) in the FMU folder, built first when missing or stale."""
    return ensure("controller", None, log), ensure("plant" if engine == "pybullet" else f"plant-{engine}", None, log)


def check_urdf(urdf: str | Path | None) -> None:
    """ScenarioError unless urdf is None or the URDF QuadrupedPlant.fmu bundles."""
    if urdf is not None and Path(urdf).resolve() != DEFAULT_URDF.resolve():
        raise ScenarioError(f"the SSP masters run QuadrupedPlant.fmu, which bundles {DEFAULT_URDF.name}; "
                            f"--urdf {urdf} needs --master native")


def check_robot(scenario: Scenario | None, master: str | None = None) -> None:
    """ScenarioError if the scenario's robot values are not the defaults QuadrupedPlant.fmu bundles,
    or it asks for what only the native master does: a heightfield from a file, the timed
    ablation, the additions of [adaptation] (the weight-following threshold only where it
    acts for sure, with a payload: elsewhere its dead band keeps it off, and the SSP runs
    without it), and with libcosim (whose fixed-step run sets no input between steps) pushes."""
    changed = non_defaults(scenario.robot) if scenario is not None else {}
    if changed:
        listed = ", ".join(f"robot.{k} = {x:g}" for k, x in changed.items())
        raise ScenarioError(f"the SSP masters run QuadrupedPlant.fmu, which bundles the default robot "
                            f"(urdf/quadruped.urdf); {listed} needs --master native")
    if scenario is None:
        return
    native_only = [what for what, used in (
        ("terrain.kind = 'heightfield' (a file)", scenario.terrain.kind == "heightfield"),
        (f"{len(scenario.pushes)} push(es) with libcosim", bool(scenario.pushes) and master == "libcosim"),
        ("ablation.timed_transitions", scenario.ablation.timed_transitions),
        ("adaptation.load_threshold", scenario.adaptation.load_threshold),
        # the weight-following threshold is the native master's; with a payload it acts
        ("adaptation.weight_threshold with a payload (or --set adaptation.weight_threshold=false)",
         scenario.adaptation.weight_threshold and not scenario.adaptation.load_threshold
         and scenario.payload.mass > 0.0)) if used]
    if native_only:
        raise ScenarioError(f"{', '.join(native_only)} needs --master native (QuadrupedPlant.fmu takes the "
                            "other terrains and a payload as parameters, a push as inputs set by fmpy-ssp)")


def write_ssp(scenario: Scenario, out_dir: str | Path, urdf: str | Path | None = None,
              log: Callable[..., object] = print) -> Path:
    """Pack the scenario into out_dir/QuadrupedWalk.ssp, or QuadrupedWalkCoordinated.ssp with
    coordination.enabled (FMUs from the FMU folder, cosim.paths.fmu_dir(), rebuilt if stale)."""
    check_urdf(urdf)
    check_robot(scenario)
    controller, plant = ensure_fmus(log, scenario.sim.engine)
    if scenario.coordinated:
        return build_ssp(out_dir, scenario, urdf, controller_fmu=controller, plant_fmu=plant,
                         coordinated=True, coordination_fmu=ensure("coordination", None, log))
    return build_ssp(out_dir, scenario, urdf, controller_fmu=controller, plant_fmu=plant)


def write_ssps(out_dir: Path, controller_fmu: Path, plant_fmu: Path, coordination_fmu: Path) -> list[Path]:
    """`cosim build --ssp`: QuadrupedWalk.ssp and QuadrupedWalkCoordinated.ssp of the default
    scenario into out_dir, from the FMUs built there."""
    return [build_ssp(out_dir, controller_fmu=controller_fmu, plant_fmu=plant_fmu),
            build_ssp(out_dir, controller_fmu=controller_fmu, plant_fmu=plant_fmu, coordinated=True,
                      coordination_fmu=coordination_fmu)]
