"""Latencies between the plant and the controllers: FIFO buffers of whole communication steps.

    lat = Latency.of(scenario.sim)            # None when every delay is 0
    lat.start(plant.read_inputs())            # before the first exchange (settling included)
    inputs = lat.sense(plant.read_inputs())   # what the controllers read at t_k
    plant.set_torques(lat.actuate(taus))      # what the joints get over [t_k, t_k + h]

A real robot reads its encoders over a bus and its actuators answer late: with
sim.joint_state_delay = d h the controllers' theta, dtheta at t_k are the plant's of
t_{k-d}; with sim.force_delay = d h their f_n is the plant's of t_{k-d}; with
sim.actuation_delay = d h the torque the controllers computed at t_k acts over
[t_{k+d}, t_{k+d+1}].  Before the buffers have filled, the controllers read the first
reading (the robot as placed) and the joints get zero torque (nothing was commanded yet).
"""

from __future__ import annotations

from collections import deque

ZERO_TORQUES = ((0.0, 0.0, 0.0),) * 4


class Latency:
    """The three FIFO buffers of one walk (steps of delay: actuation, joint states, f_n)."""

    def __init__(self, actuation: int, joint_states: int, force: int):
        for name, d in (("actuation", actuation), ("joint_states", joint_states), ("force", force)):
            if isinstance(d, bool) or not isinstance(d, int) or d < 0:
                raise ValueError(f"Latency: {name} = {d!r} must be a whole number of steps >= 0")
        self.actuation, self.joint_states, self.force = actuation, joint_states, force
        self._tau = self._js = self._f = None

    @classmethod
    def of(cls, sim) -> Latency | None:
        """The latencies of a scenario's sim section, None when every delay is 0."""
        steps = [sim.delay_steps(n) for n in ("actuation_delay", "joint_state_delay", "force_delay")]
        return cls(*steps) if any(steps) else None

    def start(self, inputs) -> None:
        """Fill the buffers: the sensors' with the first reading (per leg (f_n, theta1..3,
        dtheta1..3)), the actuators' with zero torques."""
        first = tuple(tuple(row) for row in inputs)
        self._js = deque([first] * self.joint_states)
        self._f = deque([first] * self.force)
        self._tau = deque([ZERO_TORQUES] * self.actuation)

    def sense(self, inputs) -> list:
        """The controllers' inputs at t_k from the plant's outputs at t_k: the joint states of
        joint_states steps ago and the f_n of force steps ago."""
        now = tuple(tuple(row) for row in inputs)
        js = self._delayed(self._js, now)
        f = self._delayed(self._f, now)
        return [(fr[0], *jr[1:]) for fr, jr in zip(f, js)]

    def actuate(self, taus) -> tuple:
        """The torques the joints get over [t_k, t_k + h]: those computed actuation steps ago."""
        return self._delayed(self._tau, tuple(tuple(t) for t in taus))

    @staticmethod
    def _delayed(fifo, now):
        if not fifo:
            return now
        fifo.append(now)
        return fifo.popleft()
