"""What a walk does to the robot besides the controllers: pushes and a payload.

    d = Disturbances(scenario)
    d.place(plant)                     # after the robot is placed, before it settles
    d.apply(plant, t)                  # before the plant's step over [t, t + h)

A push's force is held over the communication steps whose start t lies in
[time, time + duration) (a zero-order hold like the torques), so its impulse is
|force| x (the steps it covers) x h, |force| duration when both are whole steps.  The
payload is attached as cosim.plant.perturbations.payload_due says (the plant FMU's rule).
"""

from __future__ import annotations

from cosim.plant.perturbations import payload_due


class Disturbances:
    """The scenario's pushes and payload for one walk."""

    def __init__(self, scenario):
        self.pushes = scenario.pushes
        self.payload = scenario.payload
        self._active = None
        self._attached = self.payload.mass == 0.0

    def force_at(self, t: float):
        """The Push acting over the step starting at t, or None."""
        for push in self.pushes:
            if push.time <= t < push.time + push.duration:
                return push
        return None

    def _attach(self, plant, t: float | None) -> None:
        if not self._attached and payload_due(self.payload.time, t):
            plant.attach_payload(self.payload.mass, self.payload.position)
            self._attached = True

    def place(self, plant) -> None:
        """After the robot is placed: attach a payload carried from the start (time 0)."""
        self._attach(plant, None)

    def apply(self, plant, t: float) -> None:
        """Set the plant's external force for the step starting at t; attach the payload."""
        push = self.force_at(t) if self.pushes else None
        if push is not self._active:
            if push is None:
                plant.set_external_force(None)
            else:
                plant.set_external_force(push.force, push.point, push.frame)
            self._active = push
        self._attach(plant, t)
