# The documentation site: `make docs` (strict; tests/integration/test_docs_site.py builds it too).
site_name: wbc_modes
site_description: Whole-body control of elastic legged robots on their nonlinear modes (modal trotting and pronking).
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
exclude_docs: |
  /range/*.py
  *.npz
nav:
  - Home: index.md
  - Guides:
      - The stack and its API: guides/stack.md
      - Scenarios and the command line: guides/scenarios.md
      - Disturbances and sweeps: guides/disturbances.md
      - Spring design and your own robot: guides/robots.md
      - Recordings: guides/recordings.md
      - Performance, tests and benchmarks: guides/performance.md
      - Paper → code: guides/paper.md
      - Reproduction results: guides/results.md
  - Reports:
      - Robustness: robustness.md
      - Robustness notes: robustness_notes.md
      - The energy range: range.md
      - Efficiency, elastic vs rigid: efficiency.md
  - API reference:
      - reference/index.md
      - reference/errors.md
      - reference/reduced.md
      - reference/modes.md
      - reference/planning.md
      - reference/controller.md
      - reference/command.md
      - reference/phase.md
      - reference/stance.md
      - reference/qp.md
      - reference/swing.md
      - reference/estimation.md
      - reference/robot.md
      - reference/design.md
      - reference/robots.md
      - reference/sim.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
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
            show_root_full_path: true
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_if_no_docstring: false
