"""The build tooling: FMUs (FMI 2.0 and 3.0 editions), SSPs, their checks, readmes, the FMI
Cross-Check export and ``ftmanip export``.  May import every layer below the analysis."""
