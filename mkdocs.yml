# The documentation site: `make docs` builds it into build/site; `make test` runs `mkdocs build --strict`.
site_name: glider_sim
site_description: A simulator of buoyancy-driven underwater gliders with a model-gap workflow
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
validation:
  links:
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
hooks:
  - bench/report.py            # renders bench/results/latest.json into the performance page
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            show_if_no_docstring: false
            filters: ["!^_"]
not_in_nav: |
  slocum_g2/
  slocum_gap/
nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Vehicles and effects: vehicles.md
  - The engine: engine.md
  - Mission controllers: mission.md
  - Slocum mission files: slocum_missions.md
  - The ROS 2 graph:
      - The graph: ros_graph.md
      - ROS 2 idioms: ros_idioms.md
  - Model-gap workflow:
      - The workflow: gap.md
      - A new deployment: deployment_calibration.md
      - Flight products: flight_model.md
      - Bounded cost: gap_cost.md
  - Forecasts: forecast.md
  - Extending: extending.md
  - Performance: performance.md
  - API:
      - The engine: api/engine.md
      - Mission controllers: api/control.md
      - The ROS 2 graph: api/ros.md
      - Model-gap workflow: api/gap.md
      - Forecasts: api/forecast.md
  - Changelog: changelog.md
