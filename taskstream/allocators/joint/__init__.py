"""The joint search (docs/joint.md): the human's action then the robot's, PUCT over two
levels (a team's: one level an agent), a transposition table kept across decisions.
`allocator.py` (settings, budget, workers), `table.py` (the tables as flat arrays),
`index.py` (their compiled hash sets), `search.py` (the pair's compiled loop),
`team_search.py` (a team's).
"""

from .allocator import JointAllocator, JointConfig, JointStats, OracleAllocator

__all__ = ["JointAllocator", "JointConfig", "JointStats", "OracleAllocator"]
