"""The world: maps, the pybullet simulator, the LiDAR, explored area, reachable space, start sets
(`starts`), one test episode and the Policy interface (`episodes`), the robot's own map
(`mapping`) and the gymnasium env `ExploreEnv`.

Everything a robot needs to drive and see; nothing here knows of networks or training.
"""
