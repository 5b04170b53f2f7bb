"""Learning agents and baseline gaits for the fufgym environment."""
