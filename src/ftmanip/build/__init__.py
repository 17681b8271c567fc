"""Building and checking what ships: FMUs (FMI 2.0 and 3.0 editions) and their runtime, SSPs, model
descriptions, readmes, validation, the FMI Cross-Check export and its experiments, ftmanip
export."""
