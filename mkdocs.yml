# The documentation site: `mkdocs build --strict` (warnings are errors) writes it to site/; `mkdocs serve` shows it
# while you edit. tests/test_docs_build.py builds it in CI, and tests/test_docs_examples.py runs the pages' shell
# examples (docs/index.md, "The examples are tests", says how).
site_name: fabc-toolkit
site_description: Symbolic derivation, proof checking and code generation for formation controllers
docs_dir: docs
site_dir: site
strict: true
theme:
  name: readthedocs
  navigation_depth: 3

nav:
  - Home: index.md
  - Commands:
      - fabc check: check.md
      - fabc reproduce and fabc report: reports.md
      - fabc simulate and fabc compare: simulate.md
      - fabc tune: tune.md
      - fabc codegen, sweep and bench: codegen.md
      - fabc firmware: firmware.md
      - fabc benchmark: benchmark.md
  - Files you write:
      - Design files: design-files.md
      - Plant files: plant-files.md
      - Proof files: proof-files.md
      - Fuzzy files (fabc fuzzy): fuzzy-files.md
  - Faults, security and exit codes: faults.md
  - Architecture: architecture.md
  - API reference:
      - Overview: api/index.md
      - toolkit.control.design: api/design.md
      - toolkit.plants: api/plants.md
      - toolkit.sim: api/simulation.md
      - toolkit.proof: api/proof.md
      - toolkit.fuzzy: api/fuzzy.md
      - toolkit.codegen: api/codegen.md
      - toolkit.report: api/report.md

# every kind of link problem is a warning, so an error of the strict build
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
  # docs/architecture.md includes ARCHITECTURE.md (paths from this file's folder)
  - pymdownx.snippets:
      base_path: [!relative $config_dir]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: false
            members_order: source
            filters: ["!^_"]
