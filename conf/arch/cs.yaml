defaults:
  - schema
  - _self_

name: cs
