site_name: semiactive
site_description: Simulate, identify and control semi-active MR-damper vehicle suspensions.
repo_name: semiactive
docs_dir: docs
strict: true
hooks:
  - scripts/mkdocs_hooks.py

theme:
  name: material
  font: false          # no web fonts: the site works offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - mkdocs-click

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
            show_submodules: false
            filters: ["!^_"]
            heading_level: 3
            members_order: source
            show_signature_annotations: false
            separate_signature: true
            show_if_no_docstring: false

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - Reproduce the paper: tutorials/paper.md
      - Identify your damper: tutorials/identify.md
      - Your own controller: tutorials/own-controller.md
      - Benchmark against the bound: tutorials/benchmark.md
      - Monte Carlo on a Dask cluster: tutorials/sweep.md
  - User guide:
      - The command line: guide/command-line.md
      - The library: guide/library.md
      - Damper identification: guide/identification.md
      - The paper's experiment: guide/paper.md
      - Benchmark and the bound: guide/benchmark.md
      - "Fronts and gain maps: the paper's question": guide/front.md
      - Plant mismatch: guide/mismatch.md
      - Monte Carlo studies: guide/sweep.md
      - Compiled code and its cache: guide/compiled-code.md
  - Design notes: design.md
  - Figures: gallery.md
  - How it is tested: testing.md
  - Timings: timings.md
  - API reference:
      - core: api/core.md
      - io: api/io.md
      - models: api/models.md
      - analysis: api/analysis.md
      - control: api/control.md
      - sim: api/sim.md
      - ident: api/ident.md
      - studies: api/studies.md
      - cli: api/cli.md
