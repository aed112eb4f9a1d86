"""The `glider-sim` command line (main.py), one module per command group: gap, forecast, slocum, bag."""
