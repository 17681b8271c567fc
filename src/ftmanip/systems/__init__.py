"""The systems: scenarios, system descriptions (components and connections), the catalogue of
shipped systems, the signal names, and the in-process loop that steps a description without FMI."""
