"""The robot-soccer tasks (attacker, deflector): a 2-D simulator of small-size
league robots, their skills, perception noise, and a corrections oracle.
"""
