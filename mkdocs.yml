# The documentation site: `mkdocs serve` to read it, `mkdocs build --strict` (CI) to check it:
# a broken link, a missing page or an unknown generated section fails the build.
site_name: racecar-zenoh
site_description: A LiDAR wall follower and a predictive safety controller for a 1/10 racecar, as Zenoh microservices
docs_dir: docs
site_dir: build/site
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
hooks:
  - docs/hooks/reference.py   # the key table and the parameter reference, from the code
exclude_docs: |
  hooks/
  *.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - admonition
  - tables
  - attr_list
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - 'Tutorial: your own follower, graded': tutorial.md
  - Concepts:
      - Key expressions: concepts/keys.md
      - The wire: concepts/wire.md
      - Two clocks: concepts/clocks.md
      - Roles: concepts/roles.md
      - How a node handles messages: concepts/nodes.md
  - Services:
      - Overview: services/index.md
      - sim: services/sim.md
      - perception: services/perception.md
      - wall_follower: services/wall-follower.md
      - safety: services/safety.md
      - mux: services/mux.md
  - Operating:
      - From another machine: operating/remote.md
      - Watch, record, replay: operating/watch-record-replay.md
      - On a real car: operating/real-car.md
      - Several cars: operating/fleet.md
      - Docker compose: operating/docker.md
      - When things fail: operating/faults.md
  - Security: security.md
  - Experiments and results:
      - Tables 1 and 2: experiments/tables.md
      - Results against the seed: experiments/results.md
      - Buildings: experiments/buildings.md
      - Scenario files: experiments/scenarios.md
      - Grading a follower: experiments/grading.md
      - Sweeps: experiments/sweeps.md
  - Benchmarks: benchmarks.md
  - Reference:
      - Parameters: reference/parameters.md
  - Contributing: contributing.md
