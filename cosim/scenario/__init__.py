"""Walk scenarios: the model (Scenario, loaded from TOML with overrides and validated once),
its typed sections, the `--set` overrides and the named scenarios shipped in shipped/."""

from cosim.scenario.model import DEFAULT_SCENARIO, Scenario, ScenarioError

__all__ = ["DEFAULT_SCENARIO", "Scenario", "ScenarioError"]
