"""lavqa_sumo: latency-aware visual question answering (LAVQA) for remotely assisted vehicles on SUMO.

Importing the package does no work: SUMO is located lazily, only when a simulation starts.
"""

__version__ = "0.1.0"
