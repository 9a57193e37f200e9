# evaluator=local
defaults:
  - /evaluator_schema@_here_
  - _self_

kind: local
