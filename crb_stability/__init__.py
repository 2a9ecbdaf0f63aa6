"""
crb_stability: joint-by-joint stability monitoring of the ABB CRB 15000 (GoFa).

Plain numpy/scipy core (``params``, ``dynamics``, ``profiles``) with thin ROS 2 nodes on top.
"""
