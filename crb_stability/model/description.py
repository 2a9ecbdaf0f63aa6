r"""
An arm from its URDF: the rigid-body dynamics of the joints it monitors, by Pinocchio.

:class:`ArmDescription` is built from URDF text (as robot_state_publisher publishes it on
``/robot_description``). It holds the chain's movable joints in ``joint_names`` order (the
URDF's revolute and continuous joints in file order when ``joint_names`` is empty); every
other movable joint (a gripper's fingers) is locked at 0 by Pinocchio's
``buildReducedModel``. Vectorised over instants, shapes ``(..., n)`` in and out:

- :meth:`~ArmDescription.moment_of_inertia`: :math:`M_{ii}(q)` [kg m^2], the diagonal of the
  joint-space mass matrix (Pinocchio's ``crba``; only its diagonal is read): the inertia the
  joint's motor turns against with every other joint held, the paper's "moment of inertia";
- :meth:`~ArmDescription.gravity_torque`: :math:`g(q)` [N m];
- :meth:`~ArmDescription.rigid_torque`: :math:`M(q)\ddot q + C(q,\dot q)\dot q + g(q)` [N m]
  (RNEA), with or without :math:`g`.

``link_length`` [m] (what turns a joint's angle into a displacement at its link's end) is read
from the kinematics at q = 0: the distance from each joint's axis to the next joint's origin
on the way to ``tool_frame``, the last to the tool frame's origin. An origin on the axis
(within :data:`ON_AXIS`: a wrist whose next axis meets it) is passed over for the next one;
where every one lies on the axis (a wrist roll with the tool on its axis), the length is the
radius of gyration :math:`\sqrt{M_{ii}(0)/m}` of the mass m the joint moves, the distance at
which that mass would have the same inertia. Derivations and assumptions: ``doc/model.md``.
No rclpy import here.
"""

from typing import NamedTuple

import numpy as np
import pinocchio

from .urdf import read_tree
from ..errors import excerpt, UrdfError

__all__ = ['ArmDescription', 'MIN_LINK_MASS', 'MONITORED_TYPES', 'ON_AXIS', 'Payload']

#: A link of the moving chain lighter than this [kg], or a body (visual or collision) without
#: ``<inertial>``, is named in :attr:`ArmDescription.light_links`: a placeholder (Gazebo's
#: 1e-5 kg, an inertial left out), whose share of M_ii is nil. A link with neither geometry nor
#: inertial is a frame (a flange, tool0) and is not named. Masses are used as the URDF gives.
MIN_LINK_MASS = 1e-3
#: An origin within this distance [m] of a joint's axis lies on it (``link_length``).
ON_AXIS = 1e-3
#: The joint types the monitor grades: one rotation. Other movable joints are locked at 0.
MONITORED_TYPES = ('revolute', 'continuous')


class Payload(NamedTuple):
    """
    A payload rigidly on the tool frame.

    ``mass`` [kg]; ``center_of_mass`` [m], shape (3,), in the tool frame; ``inertia``
    [kg m^2], shape (6,), about the centre of mass in the tool frame's axes, in URDF's order
    ixx, ixy, ixz, iyy, iyz, izz (zeros: a point mass).
    """

    mass: float
    center_of_mass: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = (0.0,) * 6

    def spatial_inertia(self):
        """Return Pinocchio's ``Inertia`` of the payload about the tool frame's origin."""
        ixx, ixy, ixz, iyy, iyz, izz = (float(v) for v in self.inertia)
        about_center = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        return pinocchio.Inertia(float(self.mass), np.asarray(self.center_of_mass), about_center)


class ArmDescription:
    """
    The rigid-body dynamics of an arm's monitored joints, from its URDF (Pinocchio).

    Build it with :meth:`from_urdf`. Attributes: ``joint_names`` (n,), ``tool_frame``,
    ``link_length`` [m] (n,), ``locked_joints`` (movable joints not monitored, locked at 0),
    ``light_links`` (links of the moving chain below :data:`MIN_LINK_MASS`), ``payload``
    (:class:`Payload` or None).
    """

    def __init__(self, model, joint_names, tool_frame, locked_joints, light_links,
                 payload=None, link_length=None, unloaded=None):
        self._model, self._data = model, model.createData()
        #: the model without the payload, which :meth:`with_payload` starts from
        self._unloaded = model if unloaded is None else unloaded
        self.joint_names, self.tool_frame = tuple(joint_names), tool_frame
        self.locked_joints, self.light_links = tuple(locked_joints), tuple(light_links)
        self.payload = payload
        joints = [model.joints[model.getJointId(name)] for name in self.joint_names]
        self._q_index = np.array([joint.idx_q for joint in joints])
        self._v_index = np.array([joint.idx_v for joint in joints])
        #: continuous joints are (cos q, sin q) in Pinocchio's configuration
        self._unit_circle = np.array([joint.nq == 2 for joint in joints])
        #: every joint revolute, in the model's own order: q is Pinocchio's configuration
        self._direct = (model.nq == model.nv == len(joints) and not self._unit_circle.any()
                        and np.array_equal(self._q_index, np.arange(len(joints)))
                        and np.array_equal(self._v_index, self._q_index))
        self.link_length = self._link_lengths() if link_length is None else link_length

    @classmethod
    def from_urdf(cls, text, joint_names=(), tool_frame='', source='robot_description'):
        """
        Build the description from URDF ``text``; ``source`` names it in errors.

        ``joint_names``: the monitored joints, in the order the results have (empty: the
        URDF's revolute and continuous joints, file order); ``tool_frame``: a link or frame
        (empty: the chain's last link, :meth:`_default_tool`).

        Raises
        ------
        crb_stability.errors.UrdfError
            The URDF does not parse, names no joint of ``joint_names``, a monitored joint is
            not a rotation, the tool frame does not exist or no monitored joint moves it, or a
            monitored joint moves no mass.

        """
        tree = read_tree(text, source)
        joint_names = _monitored(tree, tuple(joint_names), source)
        try:
            full = pinocchio.buildModelFromXML(text)
        except (ValueError, RuntimeError) as error:
            raise UrdfError(source, f"Pinocchio cannot build it ({error}); urdfdom's reason is "
                                    'on stderr') from None
        locked = tuple(j.name for j in tree.movable() if j.name not in joint_names)
        model = pinocchio.buildReducedModel(
            full, [full.getJointId(name) for name in locked], pinocchio.neutral(full))
        tool_frame = tool_frame or _default_tool(tree, model, joint_names)
        _check_tool(model, tool_frame, joint_names, source)
        _check_mass(model, joint_names, source)
        light = tuple(link for link in tree.moved_links(joint_names)
                      if (tree.masses[link] or 0.0) < MIN_LINK_MASS
                      and (link in tree.bodies or tree.masses[link] is not None))
        return cls(model, joint_names, tool_frame, locked, light)

    @property
    def n_joints(self):
        """Return the number of monitored joints n."""
        return len(self.joint_names)

    def with_payload(self, payload):
        """Return this arm carrying ``payload`` (:class:`Payload`; None: without one)."""
        model = pinocchio.Model(self._unloaded)
        if payload is not None:
            frame = model.frames[model.getFrameId(self.tool_frame)]
            model.appendBodyToJoint(frame.parentJoint, payload.spatial_inertia(),
                                    frame.placement)
        return ArmDescription(model, self.joint_names, self.tool_frame, self.locked_joints,
                              self.light_links, payload, self.link_length, self._unloaded)

    def moment_of_inertia(self, q):
        """
        Return M_ii(q) [kg m^2] of each monitored joint.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint positions [rad], ``joint_names`` order.

        Returns
        -------
        ndarray, shape (..., n)

        """
        return self._each(q, _diagonal)[0]

    def inertia_and_gravity(self, q):
        """Return :meth:`moment_of_inertia` and :meth:`gravity_torque` of ``q`` in one pass."""
        return self._each(q, _diagonal, _gravity)

    def gravity_torque(self, q):
        """Return g(q) [N m], shape (..., n), of joint positions ``q`` [rad], shape (..., n)."""
        return self._each(q, _gravity)[0]

    def rigid_torque(self, q, dq, ddq, gravity=True):
        """
        Return the rigid-body joint torque [N m] (RNEA), shape (..., n).

        ``q`` [rad], ``dq`` [rad/s], ``ddq`` [rad/s^2], each shape (..., n); ``gravity``:
        with g(q), else M(q) ddq + C(q, dq) dq alone.
        """
        q = np.asarray(q)
        dq, ddq = (self._velocities(np.broadcast_to(x, q.shape)) for x in (dq, ddq))

        def torque(model, data, c, k):
            return pinocchio.rnea(model, data, c, dq[k], ddq[k])

        if gravity:
            return self._each(q, torque)[0]
        tau, g = self._each(q, torque, _gravity)
        return tau - g

    def forward_dynamics(self, q, dq, tau):
        r"""
        Return :math:`\ddot q = M(q)^{-1}(\tau - C(q,\dot q)\dot q - g(q))` [rad/s^2], shape (n,).

        One instant (Pinocchio's ABA): ``q`` [rad], ``dq`` [rad/s], ``tau`` [N m], each (n,).
        """
        if self._direct:
            return pinocchio.aba(self._model, self._data, q, dq, tau)
        configuration = self._configurations(q)[0][0]
        velocity, torque = self._velocities(dq)[0], self._velocities(tau)[0]
        return pinocchio.aba(self._model, self._data, configuration, velocity,
                             torque)[self._v_index]

    def mass_matrix(self, q):
        """Return the whole joint-space mass matrix M(q) [kg m^2], (n, n), of one pose (n,)."""
        configuration = self._configurations(q)[0][0]
        upper = pinocchio.crba(self._model, self._data, configuration)
        whole = np.triu(upper) + np.triu(upper, 1).T
        return whole[np.ix_(self._v_index, self._v_index)]

    def gravity_stiffness(self, q):
        """Return dg/dq [N m/rad], (n, n), of one pose ``q`` (n,) [rad] (Pinocchio's own)."""
        configuration = self._configurations(q)[0][0]
        derivative = pinocchio.computeGeneralizedGravityDerivatives(self._model, self._data,
                                                                    configuration)
        return derivative[np.ix_(self._v_index, self._v_index)]

    def potential_energy(self, q):
        """Return the potential energy of gravity [J] of one pose ``q`` (n,) [rad]."""
        configuration = self._configurations(q)[0][0]
        return float(pinocchio.computePotentialEnergy(self._model, self._data, configuration))

    def _configurations(self, q):
        """Return Pinocchio's configurations (K, nq) of ``q`` (..., n), and the batch shape."""
        q = np.asarray(q)
        if q.shape[-1:] != (self.n_joints,):
            raise ValueError(f'joint positions of shape {q.shape}: the last axis must hold the '
                             f'{self.n_joints} joints of joint_names')
        flat = q.reshape(-1, self.n_joints)
        if self._direct:
            return np.ascontiguousarray(flat), q.shape[:-1]
        out = np.zeros((len(flat), self._model.nq))
        circle = self._unit_circle
        out[:, self._q_index[~circle]] = flat[:, ~circle]
        out[:, self._q_index[circle]] = np.cos(flat[:, circle])
        out[:, self._q_index[circle] + 1] = np.sin(flat[:, circle])
        return out, q.shape[:-1]

    def _velocities(self, x):
        flat = np.reshape(x, (-1, self.n_joints))
        out = np.zeros((len(flat), self._model.nv))
        out[:, self._v_index] = flat
        return out

    def _each(self, q, *calls):
        """
        Return, per ``call(model, data, configuration, k)`` (nv,), its values at each instant.

        One loop over the instants for every call; the monitored joints are picked after it.
        A tuple of (..., n) arrays, one per call.
        """
        configurations, shape = self._configurations(q)
        model, data = self._model, self._data
        every = [np.empty((len(configurations), model.nv)) for _ in calls]
        for k, configuration in enumerate(configurations):
            for values, call in zip(every, calls):
                values[k] = call(model, data, configuration, k)
        shape += (self.n_joints,)
        return tuple(values[:, self._v_index].reshape(shape) for values in every)

    def _link_lengths(self):
        """Return each joint's link length [m] at q = 0 (module docstring)."""
        model, data = self._model, self._data
        configuration, _ = self._configurations(np.zeros(self.n_joints))
        pinocchio.computeJointJacobians(model, data, configuration[0])
        pinocchio.updateFramePlacements(model, data)
        tool = model.frames[model.getFrameId(self.tool_frame)]
        inertia = self.moment_of_inertia(np.zeros(self.n_joints))
        lengths = np.empty(self.n_joints)
        for i, name in enumerate(self.joint_names):
            joint = model.getJointId(name)
            # the speed of a point x per unit joint rate is |v_O + a x x|, its distance to the axis
            column = np.reshape(data.J, (6, -1))[:, self._v_index[i]]   # (6,) when nv is 1
            points = _points_after(model, data, joint, tool)
            distances = [np.linalg.norm(column[:3] + np.cross(column[3:], x)) for x in points]
            off_axis = [d for d in distances if d > ON_AXIS]
            gyration = np.sqrt(inertia[i] / _moved_mass(model, joint))
            lengths[i] = off_axis[0] if off_axis else gyration
        return lengths


def _diagonal(model, data, configuration, k):
    """Return the diagonal of the joint-space mass matrix M(q) (crba; the diagonal is read)."""
    return pinocchio.crba(model, data, configuration).diagonal()


def _gravity(model, data, configuration, k):
    """Return g(q)."""
    return pinocchio.computeGeneralizedGravity(model, data, configuration)


def _points_after(model, data, joint, tool):
    """Return world points after ``joint``: later joints' origins toward ``tool``, its origin."""
    path = list(model.supports[tool.parentJoint])
    if joint in path:
        later = path[path.index(joint) + 1:]
        return [data.oMi[j].translation for j in later] + [data.oMf[model.getFrameId(
            tool.name)].translation]
    # off the tool's path: the frames of its branch (its joints' frames among them), in order
    subtree = list(model.subtrees[joint])
    return [data.oMf[f].translation for f, frame in enumerate(model.frames)
            if frame.parentJoint in subtree]


def _moved_mass(model, joint):
    """Return the mass [kg] that ``joint`` moves: its bodies' and those of the joints after it."""
    return sum(model.inertias[j].mass for j in model.subtrees[joint])


def _check_mass(model, joint_names, source):
    """Refuse monitored joints that move no mass, or no inertia about their axis at q = 0."""
    inertia = pinocchio.crba(model, model.createData(), pinocchio.neutral(model)).diagonal()
    empty = [name for name in joint_names
             if _moved_mass(model, model.getJointId(name)) <= 0
             or inertia[model.joints[model.getJointId(name)].idx_v] <= 0]
    if empty:
        raise UrdfError(source, f'joint(s) {", ".join(empty)} move no mass: every link they '
                                'move has no <inertial>, a mass of 0, or its mass on the axis')


def _monitored(tree, joint_names, source):
    """Return the monitored joints' names, checked against the URDF's joints."""
    kinds = {joint.name: joint.kind for joint in tree.joints}
    if not joint_names:
        joint_names = tuple(j.name for j in tree.joints if j.kind in MONITORED_TYPES)
        if not joint_names:
            raise UrdfError(source, 'no revolute or continuous joint: nothing to monitor')
    movable = [j.name for j in tree.movable()]
    for name in joint_names:
        if name not in kinds:
            raise UrdfError(source, f'joint_names has {excerpt(name)}, which is not a joint of '
                                    f'the URDF; its movable joints: {excerpt(movable)}')
        if kinds[name] not in MONITORED_TYPES:
            raise UrdfError(source, f'joint {excerpt(name)} is {kinds[name]}: the monitor '
                                    f'grades {" and ".join(MONITORED_TYPES)} joints only')
    if len(set(joint_names)) != len(joint_names):
        raise UrdfError(source, f'joint_names repeats a joint: {excerpt(list(joint_names))}')
    return joint_names


def _default_tool(tree, model, joint_names):
    """
    Return the chain's last link: past the deepest monitored joint, through fixed joints.

    From the child link of the monitored joint with the most joints above it, follow fixed
    joints while there is exactly one (a flange, then tool0); stop where the tree branches.
    """
    depth = {name: len(model.supports[model.getJointId(name)]) for name in joint_names}
    last = max(joint_names, key=lambda name: depth[name])
    link = next(j.child for j in tree.joints if j.name == last)
    while True:
        fixed = [j for j in tree.joints if j.parent == link and j.kind == 'fixed']
        if len(fixed) != 1:
            return link
        link = fixed[0].child


def _check_tool(model, tool_frame, joint_names, source):
    if not model.existFrame(tool_frame):
        links = [f.name for f in model.frames if f.type == pinocchio.FrameType.BODY]
        raise UrdfError(source, f'tool_frame {excerpt(tool_frame)} is no link or frame of the '
                                f'URDF; its links: {excerpt(links)}')
    parent = model.frames[model.getFrameId(tool_frame)].parentJoint
    moving = {model.getJointId(name) for name in joint_names}
    if not moving & set(model.supports[parent]):
        raise UrdfError(source, f'tool_frame {excerpt(tool_frame)} is moved by none of '
                                f'joint_names')
