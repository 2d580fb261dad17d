site_name: fuzzyflight
site_description: Adaptive fuzzy flight control on a JAX float64 core
docs_dir: docs
strict: true
validation:
  anchors: warn
exclude_docs: |
  _hooks/
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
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
            heading_level: 3
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true
hooks:
  - docs/_hooks/generated.py
nav:
  - Home: index.md
  - Quick start: quickstart.md
  - Concepts: concepts.md
  - Seeds:
      - "Seed 000: quadrotor position (AFFLC)": seed000.md
      - "Seed 001: quadrotor attitude (DO-AFSMPC)": seed001.md
      - "Seed 002: hypersonic vehicle (FAHV)": seed002.md
      - "Seed 000 in detail": quadrotor.md
      - "Seed 001 in detail": attitude.md
      - "Seed 002 in detail": hypersonic.md
  - Using it:
      - Scenarios: scenarios.md
      - Campaigns: campaigns.md
      - Tuning: tuning.md
      - Benchmark: benchmark.md
      - Examples: examples.md
  - Building blocks:
      - Fuzzy systems: fuzzy.md
      - Estimation: estimation.md
      - Optimisation and MPC: optim.md
  - Extending (plugins): extending.md
  - Reference:
      - Command line: cli.md
      - Python API: api.md
      - Architecture: architecture.md
      - Runtime: runtime.md
      - Assumptions: assumptions.md
      - Performance: performance.md
      - References: references.md
