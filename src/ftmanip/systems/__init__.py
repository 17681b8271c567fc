"""The systems: scenarios, the descriptions of components and connections, the signal names and
the in-process loop that steps a description.  May import core and models."""
