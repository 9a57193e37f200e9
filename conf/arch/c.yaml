defaults:
  - schema
  - _self_

name: c
