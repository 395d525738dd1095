site_name: ftrobot
site_description: Design kinematically fault-tolerant redundant robot arms and measure their fault-tolerant workspace, on Pinocchio
repo_name: ftrobot
docs_dir: docs
strict: true

validation:
  omitted_files: info   # a page missing from the nav is built anyway
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  font: false            # no Google Fonts: the site works offline
  features:
    - navigation.sections
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo

nav:
  - Home: index.md
  - Concepts: concepts.md
  - Architecture: architecture.md
  - Tutorial: tutorial.md
  - Your own arm: own_arm.md
  - Command line: cli.md
  - Reproduction: reproduction.md
  - Benchmarks: benchmarks.md
  - Permutation sweep: sweep.md
  - Many machines (Dask): cluster.md
  - Comparing arms: compare.md
  - PA-10-like arm: pa10.md
  - After a failure: failure.md
  - Artificial limits: limits.md
  - Self-motion: self_motion.md
  - Path planning: planning.md
  - Design search: design_search.md
  - Design search runs: design_search_runs.md
  - Reliability: reliability.md
  - API reference: api.md

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_if_no_docstring: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.details

extra_javascript:
  # MathJax renders the \( \) and \[ \] that arithmatex writes, at view time
  # (the build itself fetches nothing).
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
