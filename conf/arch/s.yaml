defaults:
  - schema
  - _self_

name: s
