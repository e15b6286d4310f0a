site_name: roughjam
site_description: Jamming of two-dimensional rough disks with tunable roughness (Ikeda, Brito, Wyart, Zamponi 2020)
docs_dir: docs
site_dir: site

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

nav:
  - Overview: index.md
  - Tutorial (notebook): tutorial.ipynb
  - The model: model.md
  - The jamming protocol: protocol.md
  - Minimisers: minimisers.md
  - "Minimisers: ideas dropped": minimisers-log.md
  - Packing files: file-format.md
  - Sweeps: sweeps.md
  - Drawing and export: drawing.md
  - Analysing with freud and OVITO: analysing.md
  - The Coulomb baseline: coulomb.md
  - "The Coulomb baseline: studies": coulomb-log.md
  - Bumpy disks: bumpy.md
  - Mechanics: mechanics.md
  - Reproducing the paper: reproduction.md
  - Performance: performance.md
  - "Performance: studies": performance-log.md
  - Architecture: architecture.md
  - Adding a model: adding-a-model.md
  - API reference: api.md

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocs-jupyter:
      execute: true
      include: ["*.ipynb"]
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            show_if_no_docstring: false
            filters: ["!^_"]

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
