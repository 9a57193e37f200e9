site_name: cskill
site_description: Context+Skill agents, evolved with NSGA-II on games whose physics change
repo_name: cskill
docs_dir: docs
exclude_docs: |
  hooks.py
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Configuration: configuration.md
  - The protocol: protocol.md
  - Domains:
      - Flappy Ball: domains/flappy-ball.md
      - LunarLander: domains/lunar-lander.md
      - Driving: domains/driving.md
      - CartPole: domains/cartpole.md
      - Pendulum: domains/pendulum.md
  - Your own domain: your-own-domain.md
  - The study: study.md
  - Baselines: baselines.md
  - Running on a cluster: cluster.md
  - Benchmarks: benchmarks.md
  - Results: results.md
  - Developing: development.md
  - API: api.md
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - md_in_html
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
