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
  - The model: model.md
  - The jamming protocol: protocol.md
  - Minimisers: minimisers.md
  - Packing files: file-format.md
  - Sweeps: sweeps.md
  - Drawing and export: drawing.md
  - The Coulomb baseline: coulomb.md
  - Mechanics: mechanics.md
  - Reproducing the paper: reproduction.md
  - Performance: performance.md
  - Adding a surface: adding-a-surface.md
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
