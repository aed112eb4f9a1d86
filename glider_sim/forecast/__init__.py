"""Mission ensembles: where will the glider surface, and will it stay inside its watch circle?

`glider-sim forecast` (cli.py) runs N members of a mission (member.py: the engine with the
controller in the loop, each with its own current error and flight-parameter draw) as Dask tasks
(ensemble.py), then writes per surfacing the 95 % ellipse, the bounding box and P(inside the watch
circle) (stats.py) as CSV, GeoJSON, JSON and a plan-view plot (output.py). truth.py checks the
ellipses' coverage against "true" runs. Nothing here imports ROS.
"""
