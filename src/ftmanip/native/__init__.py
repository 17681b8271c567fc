"""The compiled code: finding a C compiler, and loading the package's libraries (the FMUs' status
shim, the FMI 3.0 front end, the master's C loop) after checking them against the FMI glue's
contract."""
