"""The simulator edge: the boundary protocol, the libsumo backend, a kinematic stand-in, SUMO files."""
