"""The Redis Streams rollout queue shared by the planner (producer) and the workers (consumer).

Design and key names: docs/queue.md. Nothing here imports a service package.
"""
