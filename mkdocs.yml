# The documentation site: pip install -e '.[docs]' && mkdocs build --strict (docs/site.md)
site_name: ntrailer
site_description: A tractor towing n off-axle trailers, stabilized at the last trailer despite wheel slip
docs_dir: docs
site_dir: site  # CI builds into a temporary folder instead (mkdocs build --site-dir)
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - search.highlight
    - content.code.copy
hooks:
  - sitegen/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - pymdownx.highlight
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Reference:
      - Command line: cli.md
      - Python API: api.md
      - Result schema: result-schema.md
  - Gallery: gallery.md
  - Guides:
      - Limits, sensing, laws, drives: practical.md
      - The safe strategy: strategy.md
      - Docking: dock.md
      - Following a path: follow.md
      - The controller in your loop: controller.md
      - Physics plant (MuJoCo): physics.md
      - Gymnasium env: gym.md
      - ROS 2, Foxglove, replay: ros.md
  - Background:
      - Paper notes and errata: paper-notes.md
      - Limits, outputs, errors: limits.md
      - Performance: performance.md
      - This site: site.md
