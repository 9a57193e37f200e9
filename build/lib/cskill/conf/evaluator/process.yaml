# evaluator=process
defaults:
  - /evaluator_schema@_here_
  - _self_

kind: process
