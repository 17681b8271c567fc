"""The command line over the library: the parser and commands, the run-output policy, the sweep's
TLS set-up."""
