"""netswarm: discrete-event network co-simulation of self-adaptive swarm-robot collective motion."""

__version__ = "0.1.0"
