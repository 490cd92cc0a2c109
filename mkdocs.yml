# The documentation site: the guides of docs/, the generated report pages, and the API reference
# rendered from the docstrings and type hints (mkdocstrings, static analysis: no build of the
# extension needed; `usr_rs._core` is read from its stub). `mkdocs build --strict` fails on any
# warning (broken links, unresolved references). The Rust crates' `cargo doc` goes to site/rust
# (.ci/run; docs/api/rust.md).
site_name: usr_rs
site_description: Simulator and analysis toolkit for planar underwater snake robots
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_submodules: true
            members_order: source
            separate_signature: true
            show_signature_annotations: true
            filters: ["!^_"]
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
not_in_nav: |
  studies/README.md
nav:
  - Home: index.md
  - Guides:
      - Ideal case: ideal.md
      - Fluid solver: fluid.md
      - Multibody model: mbs.md
      - Coupling: coupling.md
      - High fidelity: hifi.md
      - Local refinement: refinement.md
      - A patch that follows the bodies: moving-patch.md
      - Stability tooling: stability.md
      - Gain tuning: tuning.md
      - Energy: energy.md
      - Gymnasium environments: envs.md
      - Cylinder wake: wake.md
      - Mounted bodies and VIV: bodies.md
      - Command line and reliability: cli.md
  - Results:
      - Results: results.md
      - Benchmarks: benchmarks.md
      - Study results: study-results.md
      - How reports are made: reports.md
  - API reference:
      - Overview: api/index.md
      - usr_rs: api/usr_rs.md
      - Parameters: api/params.md
      - Scenarios: api/scenarios.md
      - Results and output: api/output.md
      - Models and controllers: api/control.md
      - Fluid, multibody, coupling: api/solvers.md
      - High fidelity: api/hifi.md
      - Stability and sweeps: api/stability.md
      - Energy and environments: api/envs.md
      - Command line: api/cli.md
      - Rust crates: api/rust.md
  - Changelog: changelog.md
