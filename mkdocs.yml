site_name: basinjax
site_description: Sample-based basin stability of multi-DoF dynamical systems, in JAX.
repo_name: basinjax
strict: true
exclude_docs: griffe_defaults.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your own model: models.md
  - Networks of oscillators: networks.md
  - Discrete-time maps: maps.md
  - Reading results: reading-results.md
  - The method:
      - Attractors and their stability: attractors.md
      - Defaults and why: defaults.md
  - Beyond basin stability: structure.md
  - Gallery:
      - gallery.md
      - "Case 1: Figs. 2, 3": gallery/case1_fig2_fig3.ipynb
      - "Case 2: Figs. 4, 5, 8": gallery/case2_fig4_fig5_fig8.ipynb
      - "The church bell: Fig. 7": gallery/bell_fig7.ipynb
      - "Networks and maps": gallery/networks_and_maps.ipynb
  - Long runs, clusters, GPUs: long-runs.md
  - Performance: performance.md
  - Limitations: limitations.md
  - The paper, reproduced: paper.md
  - Architecture: architecture.md
  - API reference: api.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocs-jupyter:  # the notebooks as stored, with their outputs: not run at build
      execute: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            docstring_style: google
            docstring_options:
              warn_missing_types: false
            show_signature_annotations: false
            separate_signature: true
            extensions:
              - docs/griffe_defaults.py:ShowDefaults
