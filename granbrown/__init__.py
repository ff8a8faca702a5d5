"""granbrown: a heavy tracer in a freely cooling granular gas — theory, DSMC and MD."""
__version__ = "0.1.0"
