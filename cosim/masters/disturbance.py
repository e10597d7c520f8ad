"""What a walk does to the robot besides the controllers: pushes, a payload, the stall watch.

    d = Disturbances(scenario)
    d.place(plant)                     # after the robot is placed, before it settles
    d.apply(plant, t)                  # before the plant's step over [t, t + h)
    status = d.stall(t, progress, n)   # at the records: None, or the stall's status

A push's force is held over the communication steps whose start t lies in
[time, time + duration) (a zero-order hold like the torques), so its impulse is
|force| x (the steps it covers) x h, |force| duration when both are whole steps.  The
payload is attached at the first step with t >= time; with time = 0 it is carried from the
start: attached when the robot is placed, before it settles (place()).  The stall watch: a walk whose trunk
advances less than min_progress_m along its start heading, with no leg switching phase,
for window_s, has stalled (the master ends it with that status; exit code 4).
"""

STALLED = "stalled"       # the first word of a stall's status


class Disturbances:
    """The scenario's pushes, payload and stall watch for one walk."""

    def __init__(self, scenario):
        self.pushes = scenario.pushes
        self.payload = scenario.payload
        self.window = scenario.stall.window_s
        self.min_progress = scenario.stall.min_progress_m
        self._active = None
        self._attached = self.payload.mass == 0.0
        self._history = []          # (t, progress, transitions) at the records

    def force_at(self, t):
        """The Push acting over the step starting at t, or None."""
        for push in self.pushes:
            if push.time <= t < push.time + push.duration:
                return push
        return None

    def place(self, plant):
        """After the robot is placed: attach a payload carried from the start (time 0)."""
        if not self._attached and self.payload.time == 0.0:
            plant.attach_payload(self.payload.mass, self.payload.position)
            self._attached = True

    def apply(self, plant, t):
        """Set the plant's external force for the step starting at t; attach the payload."""
        push = self.force_at(t) if self.pushes else None
        if push is not self._active:
            if push is None:
                plant.set_external_force(None)
            else:
                plant.set_external_force(push.force, push.point, push.frame)
            self._active = push
        if not self._attached and t >= self.payload.time:
            plant.attach_payload(self.payload.mass, self.payload.position)
            self._attached = True

    def stall(self, t, progress, transitions):
        """None while walking; the status string once the last window_s saw less than
        min_progress_m of progress [m] and no new transition (transitions: their count)."""
        if self.window <= 0.0:
            return None
        h = self._history
        h.append((t, progress, transitions))
        while len(h) > 1 and t - h[1][0] >= self.window:
            h.pop(0)
        t0, p0, n0 = h[0]
        if t - t0 >= self.window and progress - p0 < self.min_progress and transitions == n0:
            return (f"{STALLED} at t = {t:.3f} s: {progress - p0:.4f} m of progress and no transition in the "
                    f"last {t - t0:.2f} s (stall.window_s = {self.window}, stall.min_progress_m = "
                    f"{self.min_progress})")
        return None
