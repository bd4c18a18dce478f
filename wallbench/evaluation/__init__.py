"""Evaluation: the policy protocol, policy loading, the runner, the results store and statistics.

wallbench eval --policy my_pkg.policies:MyPolicy --tasks all --splits id,ood --episodes 50 --workers 2
"""
