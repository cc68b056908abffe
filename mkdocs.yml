site_name: robodyn
site_description: Robot manipulator dynamics, textbook-faithful, on Pinocchio
docs_dir: docs
strict: true
theme:
  name: material
nav:
  - Home: index.md
  - The dynamics: dynamics.md
  - Loading robots: loading.md
  - Your robot: your_robot.md
  - The textbook arms: arms.md
  - Properties: properties.md
  - Identification: identification.md
  - Simulation: simulation.md
  - Controllers with memory: controllers.md
  - Control: control.md
  - Realistic runs: realistic.md
  - Task space: taskspace.md
  - Actuators: actuators.md
  - Symbolic derivation: symbolic.md
  - Many states, many runs: scale.md
  - The viewer: viewer.md
  - Conventions: conventions.md
  - Errors: errors.md
  - Command line: cli.md
  - Speed: speed.md
  - Compiled dynamics: compiled.md
  - Development: development.md
  - API reference: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false  # "Kp, Kv: gains ..." documents two at once
              warn_missing_types: false  # the signatures carry the types
            show_source: false
            show_root_heading: false
            heading_level: 3
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
