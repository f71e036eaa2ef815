"""The fast path: flat weight tensors with a hand-written backward pass, and populations that
train K runs in one process in lock step.

Both are proven equal, number for number, to the plain torch path in `explore_kit.learn`.
"""
