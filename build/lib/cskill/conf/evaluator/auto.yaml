# evaluator=auto
defaults:
  - /evaluator_schema@_here_
  - _self_

kind: auto
