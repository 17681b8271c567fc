"""The models: the paper's plant, trajectory and control laws, the sensors and the drive, each
component one module with its parameters, its model and its kind; FMI-neutral plain Python.
May import core."""
