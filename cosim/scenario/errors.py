"""The scenario's one error: every invalid value named, all at once (exit code 3)."""


class ScenarioError(ValueError):
    """An invalid scenario; .problems names every invalid value (the message lists them)."""

    def __init__(self, problems):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        if len(self.problems) == 1:
            text = self.problems[0]
        else:
            text = f"{len(self.problems)} problems in the scenario:\n" + "\n".join(
                f"  - {p}" for p in self.problems)
        super().__init__(text)
