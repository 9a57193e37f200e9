# evaluator=ray: Ray actors; evaluator.address=auto|ray://host:port joins a cluster (unset: a local one)
defaults:
  - /evaluator_schema@_here_
  - _self_

kind: ray
address: null        # null: start a local cluster; "auto": the cluster `ray start` made here; "ray://host:10001": a remote one
num_actors: null     # null: the CPUs the cluster reports / cpus_per_actor
cpus_per_actor: 1.0
