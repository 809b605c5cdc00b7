"""MuJoCo as a contact plant driven by smarthand's controllers (optional: ``pip install 'smarthand[mujoco]'``).

``plant`` (the MuJoCo model of a scenario's hand and the sampled control loop; `simulate_mujoco`, the free-motion
run that equals the compiled engine's zero-order-hold loop), ``grasp`` (a grasp: approach, contact, support
removed, hold; `simulate_grasp`), ``result`` (`GraspResult`). MuJoCo is imported inside functions only.
"""

from smarthand.simulation.contact.grasp import simulate_grasp
from smarthand.simulation.contact.plant import MujocoPlant, simulate_mujoco
from smarthand.simulation.contact.result import GraspResult

__all__ = ["GraspResult", "MujocoPlant", "simulate_grasp", "simulate_mujoco"]
