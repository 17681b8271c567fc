"""The compiled libraries: finding a C compiler and loading the package's native code (the FMUs'
status shim, the FMI 3.0 front end, the master's loop), checked against the FMI glue's contract.
May import core and fmi."""
