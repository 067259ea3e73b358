"""Who decides what the ego executes: decision methods (a registry), visual questions, the remote operator.

Importing the package registers the built-in methods (:mod:`.methods` holds ``proceed`` and the
registry, :mod:`.operator` the operator methods, :mod:`.human` the console's, answered by a person).
"""

from lavqa_sumo.decision import human, methods, operator  # noqa: F401  (registers the built-in methods)
