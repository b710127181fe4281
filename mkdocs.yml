site_name: flexarm
site_description: Simulation and control of single-link flexible manipulators touching their environment
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Tutorials:
      - Quick start: tutorials/quickstart.md
      - The paper's reproduction: tutorials/paper.md
      - Your own controller: tutorials/own-controller.md
      - Monte Carlo and sweeps: tutorials/monte-carlo.md
      - Tuning the gains: tutorials/tuning.md
      - Identifying your arm: tutorials/identify.md
      - The stability check: tutorials/stability.md
      - Reinforcement learning: tutorials/reinforcement-learning.md
  - The model: model.md
  - Conventions: conventions.md
  - Guides:
      - Architecture: architecture.md
      - Controllers: controllers.md
      - Studies: studies.md
      - Studies on Dask: cluster.md
      - Compiling: compiling.md
      - Stability (§4): stability.md
  - API reference: api.md
markdown_extensions:
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.arithmatex
hooks:
  - docs/hooks/sphinx_roles.py
plugins:
  - search
  - markdown-exec
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            heading_level: 2
            members_order: source
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
