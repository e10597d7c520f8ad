"""What a walk's records mean, computed from them alone (no physics, no FMUs): the gait
figures (gait), the verdict, the recovery after disturbances, the statics of the support,
the tuner's objectives, the summary and its JSON schema."""
