# The servogantry documentation site.
#   pip install -e ".[docs]"
#   mkdocs serve             # live preview on http://127.0.0.1:8000
#   mkdocs build --strict    # what CI runs: any warning (broken link, missing API
#                            # entry, failing example or code block) fails the build
# The build is offline: no remote inventories, fonts or plugins that fetch anything.
site_name: servogantry
site_description: >-
  Simulate, control, identify and deploy high-precision servo stages with dynamic
  (LuGre) friction: the adaptive sliding-mode controller with a dual observer.
docs_dir: docs
site_dir: build/site  # git ignores build/
exclude_docs: |
  _scripts/
  _templates/

theme:
  name: material
  font: false  # no Google Fonts
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - toc.follow
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: light mode}

hooks:
  - docs/_scripts/hooks.py

plugins:
  - search
  - gen-files:
      scripts:
        - docs/_scripts/gen_pages.py
  - markdown-exec
  - mkdocstrings:
      default_handler: python
      custom_templates: docs/_templates
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            docstring_section_style: list
            extensions:
              - griffe_pydantic: {schema: false}
              - docs/_scripts/griffe_rst_roles.py:RstRoles
            heading_level: 2
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_source: false
            show_if_no_docstring: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: false
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.tabbed:
      alternate_style: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

watch:
  - src/servogantry
  - examples
  - benchmarks/README.md

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - Scenarios and default parameters: scenarios.md
      - Controllers: controllers.md
      - Comparison protocols: protocols.md
      - Outputs and the HTML report: report.md
      - The X-Y gantry and paths: gantry.md
      - "Real logs: the record file": records.md
      - Identification: identification.md
      - Friction from a measured log: friction-from-a-log.md
      - Validation: validation.md
      - Sweeps: sweeps.md
      - "Gymnasium environments": envs.md
      - Flexible stages and actuators: dynamics.md
      - Command filters: filters.md
      - Frequency response and margins: frequency.md
      - Linear models for design: linear-models.md
      - Code generation: codegen.md
      - The C real-time runner: runner.md
      - Real time: realtime.md
      - Examples: examples.md
  - Theory: theory.md
  - Results:
      - How the controllers compare: comparison.md
      - Reproduction tables: reproduce.md
      - Benchmarks: benchmarks.md
  - Reference:
      - Scenario file: reference/scenario-file.md
      - API:
          - api/index.md
          - servogantry: api/servogantry.md
          - servogantry.simulation: api/servogantry.simulation.md
          - servogantry.controllers: api/servogantry.controllers.md
          - servogantry.models: api/servogantry.models.md
          - servogantry.models.friction: api/servogantry.models.friction.md
          - servogantry.frequency: api/servogantry.frequency.md
          - servogantry.comparison: api/servogantry.comparison.md
          - servogantry.envs: api/servogantry.envs.md
          - servogantry.tuning: api/servogantry.tuning.md
          - servogantry.records: api/servogantry.records.md
          - servogantry.identification: api/servogantry.identification.md
          - servogantry.sweeps: api/servogantry.sweeps.md
          - servogantry.codegen: api/servogantry.codegen.md
          - servogantry.realtime: api/servogantry.realtime.md
