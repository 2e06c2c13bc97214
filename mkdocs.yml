site_name: vvtlab
site_description: Closed-loop multi-rate identification, OCC control design and virtual benches for VVT actuators
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  features:
    - navigation.sections
nav:
  - Home: index.md
  - Conventions: conventions.md
  - Virtual plants: plants.md
  - Browser workbench: app.md
  - FMUs (Simulink, OpenModelica, fmpy): fmu.md
  - Thesis reproduction: reproduction.md
  - Examples: examples.md
  - API reference:
      - identify: api/identify.md
      - occ and design: api/occ.md
      - simulate: api/simulate.md
      - records and model files: api/io.md
      - plotting: api/plotting.md
      - sweeps: api/sweep.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 2
            members_order: source
            merge_init_into_class: true
            separate_signature: true
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
