"""The command line over the library (``ftmanip``).  May import every layer."""
