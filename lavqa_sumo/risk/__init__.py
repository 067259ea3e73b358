"""The paper's risk quantities, pure numpy: geometry, collision probability, tracking, prediction, LICP, LICOM."""
