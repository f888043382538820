"""Plants: what the controller drives, behind one interface (``base.Plant``).

``MujocoPlant`` simulates the robot model (``robot``) in MuJoCo, applies the scripted pushes
(``pushes``), senses the soles' contacts (``sensing``) and checks the fall criteria;
``LipmPlant`` is the ideal pendulum. The push schedule stays here: no controller sees it.
"""
