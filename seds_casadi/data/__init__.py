"""Demonstrations: containers, file readers, the LASA data, preprocessing, order-2 states.

- :mod:`~seds_casadi.data.demos`: ``Demo``, ``Demos``, the target, the ``(X, Xd, attractor)`` check;
- :mod:`~seds_casadi.data.files`: strict ``.npz`` and ``.csv`` readers;
- :mod:`~seds_casadi.data.rosbag`: demos from ROS bags (the ``rosbag`` extra);
- :mod:`~seds_casadi.data.lasa`: the LASA handwriting shapes and protocol P1;
- :mod:`~seds_casadi.data.preprocess`: velocities, subsampling, trimming, shifting;
- :mod:`~seds_casadi.data.states`: the ``[x; v]`` states of second-order motions;
- :mod:`~seds_casadi.data.synthetic`: demos with known answers.

May import: :mod:`seds_casadi.core`, :mod:`seds_casadi.model`.
"""
