r"""MuJoCo as the plant: the model of a scenario's hand, and the sampled control loop that drives it.

The loop is a digital controller with zero-order hold. Every control period :math:`h` (MuJoCo's step,
`MujocoSettings.timestep`, default 1 ms) the controller reads MuJoCo's joint state ``qpos``, ``qvel`` at
:math:`t_k`, computes the joint torques, and writes them to the motors (``data.ctrl``, gear 1, unlimited);
MuJoCo then integrates one step (RK4 by default: the torque is held over its four stages) with contact and
friction. A controller's internal state (the PID's integral :math:`z`) advances as
:math:`z_{k+1} = z_k + h\,\dot z(t_k)`, the rate held over the period as the torque is.

That is the compiled engine's ``sampling="zoh"`` loop (`smarthand.simulation.simulate_compiled`): with no object,
no joint limits and the coupling left to the motors (the engine's plant has neither limits nor a constraint),
the two integrate the same equations with the same method and agree to rounding and to the MuJoCo model's
agreement with smarthand's dynamics (`smarthand.models.mjcf`, 1e-10 relative) — `simulate_mujoco`, tested to
1e-6 rad over the paper's 20 s runs for every compiled controller.

MuJoCo is an optional dependency (``pip install 'smarthand[mujoco]'``), imported inside the functions here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.control.controllers import make_controller
from smarthand.control.grasp import SampledLaw
from smarthand.models.hand_presets import scenario_hand
from smarthand.models.mjcf import GraspObject, MujocoSettings, hand_to_mjcf
from smarthand.models.scenario import Scenario
from smarthand.models.spatial import Hand
from smarthand.simulation.preparation import scenario_reference
from smarthand.simulation.result import RUNAWAY_TORQUE, SimulationDivergedError, SimulationResult, divergence_message

__all__ = ["MujocoPlant", "OffscreenCamera", "import_mujoco", "render", "simulate_mujoco"]


def import_mujoco():
    """The `mujoco` module, or a one-line `SmarthandError` with the install hint.

    Returns
    -------
    module
    """
    try:
        import mujoco
    except ImportError:
        raise SmarthandError("the contact plant needs MuJoCo: pip install 'smarthand[mujoco]'") from None
    return mujoco


class MujocoPlant:
    """A hand (some or all of a scenario's fingers) and its objects compiled into MuJoCo, with index maps.

    Parameters
    ----------
    scenario : Scenario
    fingers : sequence of str
        The fingers to put in the model (keys of ``scenario.fingers``), in order.
    objects : sequence of GraspObject, optional
        Free bodies, each on its support (a weld) until `release`.
    settings : MujocoSettings, optional
        Default the scenario's (``[mujoco]``, `Scenario.mujoco`).
    limits : bool
        Joint limits in the model (default True).
    coupling : {"equality", "actuated"}
        Couplings as equality constraints (default) or left to the motors.
    link_collisions : bool
        Whether the links' capsules touch objects (default) or only the pads.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    hand : Hand
        The hand of the model (only `fingers`).
    xml : str
        The MJCF text.
    qpos, dof, ctrl : dict of str to ndarray of int
        Per finger: the joints' addresses in ``qpos``, in ``qvel`` and the motors' in ``ctrl``.
    """

    def __init__(
        self,
        scenario: Scenario,
        fingers: Sequence[str],
        *,
        objects: Sequence[GraspObject] = (),
        settings: MujocoSettings | None = None,
        limits: bool = True,
        coupling: str = "equality",
        link_collisions: bool = True,
    ) -> None:
        mujoco = import_mujoco()
        full = scenario_hand(scenario)
        fingers = list(fingers)
        if not fingers:
            raise SmarthandError("`fingers` must name at least one finger, got none")
        for name in fingers:
            if name not in full.finger_names:
                raise SmarthandError(f"`fingers` must be among {list(full.finger_names)}, got {name!r}")
        pick = [full.finger_names.index(name) for name in fingers]
        self.hand = Hand(
            full.name, tuple(full.fingers[i] for i in pick), tuple(full.mounts[i] for i in pick), full.palm,
            full.orientation, full.g,
        )  # fmt: skip
        self.settings = scenario.mujoco if settings is None else settings
        self.objects = tuple(objects)
        self.xml = hand_to_mjcf(
            self.hand, objects=self.objects, settings=self.settings, limits=limits, coupling=coupling,
            link_collisions=link_collisions,
        )  # fmt: skip
        self.mujoco = mujoco
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qpos, self.dof, self.ctrl = {}, {}, {}
        for f in self.hand.fingers:
            self.qpos[f.name] = np.array([m.joint(j.name).qposadr[0] for j in f.joints])
            self.dof[f.name] = np.array([m.joint(j.name).dofadr[0] for j in f.joints])
            self.ctrl[f.name] = np.array([m.actuator(f"{j.name}_motor").id for j in f.joints])
        self.pad_geoms = {f.name: self._finger_geoms(f) for f in self.hand.fingers}
        self.object_geoms = {o.name: m.geom(f"{o.name}_geom").id for o in self.objects}

    def _finger_geoms(self, finger) -> frozenset[int]:
        bodies = {self.model.body(lk.name).id for lk in finger.links}
        return frozenset(g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] in bodies)

    @property
    def timestep(self) -> float:
        """MuJoCo's step, the control period [s]."""
        return float(self.model.opt.timestep)

    def set_state(self, finger: str, q, dq) -> None:
        """Set one finger's joint angles and rates.

        Parameters
        ----------
        finger : str
        q, dq : array_like, shape (n,)
            Joint angles [rad] and rates [rad/s].
        """
        self.data.qpos[self.qpos[finger]] = q
        self.data.qvel[self.dof[finger]] = dq

    def state(self, finger: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One finger's measured joint angles [rad] and rates [rad/s], shape (n,) each (copies).

        Parameters
        ----------
        finger : str

        Returns
        -------
        q, dq : ndarray, shape (n,)
        """
        return self.data.qpos[self.qpos[finger]].copy(), self.data.qvel[self.dof[finger]].copy()

    def release(self, name: str) -> None:
        """Remove the support of object `name`: deactivate its weld.

        Parameters
        ----------
        name : str
            The object's name.
        """
        self.data.eq_active[self.model.equality(f"{name}_support").id] = 0

    def forward(self) -> None:
        """``mj_forward``: positions, contacts and forces at the current state."""
        self.mujoco.mj_forward(self.model, self.data)

    def step(self) -> None:
        """One MuJoCo step with the torques in ``data.ctrl`` held."""
        self.mujoco.mj_step(self.model, self.data)


class OffscreenCamera:
    """A free camera rendering a plant offscreen (MuJoCo's `Renderer`; set ``MUJOCO_GL=egl`` before MuJoCo loads).

    Parameters
    ----------
    plant : MujocoPlant
    lookat : array_like, shape (3,)
        The point the camera looks at, world frame [m].
    distance : float
        Camera distance [m].
    azimuth, elevation : float
        Camera angles [deg].
    width, height : int
        Image size [px] (at most the model's offscreen buffer, 960 x 720).

    Raises
    ------
    SmarthandError
        If offscreen rendering is not available here (one line with MuJoCo's reason).
    """

    def __init__(self, plant: MujocoPlant, *, lookat, distance: float = 0.12, azimuth: float = 90.0,
                 elevation: float = -15.0, width: int = 640, height: int = 480) -> None:  # fmt: skip
        mujoco = plant.mujoco
        try:
            self._renderer = mujoco.Renderer(plant.model, height, width)
        except Exception as exc:  # no GL context: MuJoCo raises its own errors, or RuntimeError
            raise SmarthandError(f"offscreen rendering is not available: {' '.join(str(exc).split())}") from None
        self._plant = plant
        self._camera = mujoco.MjvCamera()
        self._camera.lookat[:] = np.asarray(lookat, dtype=float)
        self._camera.distance, self._camera.azimuth, self._camera.elevation = distance, azimuth, elevation

    def capture(self) -> NDArray[np.uint8]:
        """The picture of the plant's current state, shape (height, width, 3)."""
        self._renderer.update_scene(self._plant.data, camera=self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        """Free the renderer's GL context."""
        self._renderer.close()


def render(plant: MujocoPlant, *, lookat, **camera) -> NDArray[np.uint8]:
    """One offscreen picture of the plant's current state (`OffscreenCamera`).

    Parameters
    ----------
    plant : MujocoPlant
    lookat : array_like, shape (3,)
        The point the camera looks at, world frame [m].
    **camera
        ``distance``, ``azimuth``, ``elevation``, ``width``, ``height`` of `OffscreenCamera`.

    Returns
    -------
    image : ndarray of uint8, shape (height, width, 3)
    """
    cam = OffscreenCamera(plant, lookat=lookat, **camera)
    try:
        return cam.capture()
    finally:
        cam.close()


def _check_torque(t: float, tau: NDArray[np.float64], max_torque: float) -> None:
    for j, v in enumerate(tau):
        if not abs(v) <= max_torque:
            raise SimulationDivergedError(divergence_message(t, "tau", j, float(v), "N m", max_torque))


def simulate_mujoco(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    settings: MujocoSettings | None = None,
    dt_out: float | None = None,
    limits: bool = False,
    coupling: str = "actuated",
    max_torque: float = RUNAWAY_TORQUE,
) -> SimulationResult:
    """Run one finger of `scenario` in free motion under a registered controller with MuJoCo as the plant.

    The finger starts at its ``initial_q``, ``initial_dq``; the controller tracks `scenario_reference` sampled
    every MuJoCo step and held (see the module docstring). The defaults (no limits, coupling left to the motors)
    make the plant smarthand's engine's, so that the run equals ``simulate_compiled(..., sampling="zoh")`` with
    ``dt`` the MuJoCo step.

    Parameters
    ----------
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    controller_name : str
        A key of `smarthand.control.CONTROLLERS`.
    settings : MujocoSettings, optional
        The step (default 1 ms) and integrator (RK4) above all; default the scenario's (``[mujoco]``).
    dt_out : float, optional
        Output sampling [s], a multiple of the step; default ``scenario.dt_out``.
    limits : bool
        Joint limits in MuJoCo's model (default False, as the engine).
    coupling : {"actuated", "equality"}
        Default ``"actuated"`` (as the engine).
    max_torque : float
        A torque of larger magnitude [N m] is divergence.

    Returns
    -------
    SimulationResult
        On the grid ``t0, t0 + dt_out, ..., tf``; ``tau`` the torque held over the step from each sample;
        ``nfev`` the number of controller evaluations; ``info`` the engine, step and integrator.

    Raises
    ------
    SimulationDivergedError
        If the torque is non-finite or exceeds `max_torque`, naming the time.
    """
    plant = MujocoPlant(scenario, [finger_name], settings=settings, limits=limits, coupling=coupling)
    h = plant.timestep
    d_out = scenario.dt_out if dt_out is None else float(dt_out)
    every = round(d_out / h)
    if every < 1 or abs(every * h - d_out) > 1e-9 * d_out:
        raise SmarthandError(f"`dt_out` must be a multiple of the step {h:g} s, got {d_out!r}")
    steps = round((scenario.tf - scenario.t0) / h)
    law = SampledLaw(make_controller(controller_name, scenario, finger_name), scenario_reference(scenario, finger_name))
    setup = scenario.fingers[finger_name]
    plant.set_state(finger_name, setup.initial_q, setup.initial_dq)
    plant.data.time = scenario.t0
    n = len(setup.initial_q)
    m = steps // every + 1
    t_out = scenario.t0 + h * every * np.arange(m)
    q_out, dq_out, tau_out = np.empty((m, n)), np.empty((m, n)), np.empty((m, n))
    q_des, dq_des = np.empty((m, n)), np.empty((m, n))
    ctrl = plant.ctrl[finger_name]
    for k in range(steps + 1):
        t = scenario.t0 + k * h
        q, dq = plant.state(finger_name)
        tau = law.command(t, q, dq)
        _check_torque(t, tau, max_torque)
        if k % every == 0:
            o = k // every
            q_out[o], dq_out[o], tau_out[o] = q, dq, tau
            ref = law.reference(t)
            q_des[o], dq_des[o] = ref[0], ref[1]
        if k == steps:
            break
        plant.data.ctrl[ctrl] = tau
        plant.step()
        law.advance(h)
    return SimulationResult(
        finger=finger_name, controller=controller_name, t=t_out, q_des=q_des, dq_des=dq_des, q=q_out, dq=dq_out,
        tau=tau_out, success=True, message="MuJoCo reached the end time", nfev=steps + 1,
        info={"engine": "mujoco", "dt": h, "steps": steps, "integrator": plant.settings.integrator,
              "sampling": "zoh"},
    )  # fmt: skip
