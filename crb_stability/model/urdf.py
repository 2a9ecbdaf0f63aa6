"""
A URDF's tree read and checked before Pinocchio builds it: errors that name what is wrong.

Pinocchio's URDF parser (urdfdom) refuses a bad file with "The XML stream does not contain a
valid URDF model." and prints its reason on the C++ stderr. :func:`read_tree` reads the XML
with the standard library first (expat: a syntax error has its line and column; entity bombs
are refused by expat's amplification limit) and checks what urdfdom checks of the rigid-body
model: one ``<robot>``, every joint's type, parent and child, a ``<limit>`` where urdfdom
requires one, numbers where numbers belong, an ``<inertial>`` with its mass and inertia (a
malformed one urdfdom drops with a message on stderr, and Pinocchio builds the link
massless), the links one tree. What it returns is the tree's shape: joints in file order, each
link's mass.
"""

from typing import NamedTuple
import xml.etree.ElementTree as ElementTree

from ..errors import excerpt, UrdfError

__all__ = ['JOINT_TYPES', 'MOVABLE_TYPES', 'read_tree', 'UrdfJoint', 'UrdfTree']

#: URDF joint types (urdfdom's).
JOINT_TYPES = ('revolute', 'continuous', 'prismatic', 'fixed', 'floating', 'planar')
#: Joint types with degrees of freedom.
MOVABLE_TYPES = ('revolute', 'continuous', 'prismatic', 'floating', 'planar')
#: urdfdom refuses these without a ``<limit effort="..." velocity="..."/>``.
_LIMITED_TYPES = ('revolute', 'prismatic')
#: An ``<inertia>``'s attributes, all required.
_INERTIA = ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')


class UrdfJoint(NamedTuple):
    """One ``<joint>``: its name, ``kind`` (its URDF type), parent and child link names."""

    name: str
    kind: str
    parent: str
    child: str


class UrdfTree(NamedTuple):
    """
    A URDF's tree: ``joints`` (:class:`UrdfJoint`, file order), ``masses`` {link: kg or None}.

    A link's mass is None when it has no ``<inertial>``; ``bodies`` are the links with a
    ``<visual>`` or ``<collision>``: a link with neither is a frame (a flange, tool0).
    """

    joints: tuple
    masses: dict
    bodies: frozenset

    def movable(self):
        """Return the movable joints (:data:`MOVABLE_TYPES`), in file order."""
        return tuple(joint for joint in self.joints if joint.kind in MOVABLE_TYPES)

    def moved_links(self, joint_names):
        """Return the links that any of ``joint_names`` moves (their descendants), file order."""
        children = {}
        for joint in self.joints:
            children.setdefault(joint.parent, []).append(joint.child)
        moved = set()
        # without recursion: a chain of thousands of links is a valid URDF
        stack = [joint.child for joint in self.joints if joint.name in joint_names]
        while stack:
            link = stack.pop()
            if link not in moved:
                moved.add(link)
                stack.extend(children.get(link, ()))
        return tuple(link for link in self.masses if link in moved)


def read_tree(text, source):
    """
    Read and check URDF ``text``; ``source`` names it in errors (a file, a parameter, a topic).

    Returns
    -------
    UrdfTree

    Raises
    ------
    crb_stability.errors.UrdfError
        The text is no XML, not one ``<robot>``, a joint or link is malformed, or the links
        are not one tree.

    """
    if not isinstance(text, str) or not text.strip():
        raise UrdfError(source, 'empty: a URDF is the XML of one <robot> element')
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise UrdfError(source, f'not XML: {error}', line=error.position[0]) from None
    if root.tag != 'robot':
        raise UrdfError(source, f'the root element is <{excerpt(root.tag)[1:-1]}>, not <robot>')
    masses, bodies = {}, set()
    # The robot's own <link> and <joint> children: a <transmission> has <joint>s of its own.
    for link in root.findall('link'):
        name = _name(link, source, 'link')
        if name in masses:
            raise UrdfError(source, f'two links are named {excerpt(name)}')
        masses[name] = _mass(link, f'link {excerpt(name)}', source)
        if link.find('visual') is not None or link.find('collision') is not None:
            bodies.add(name)
    joints = []
    for element in root.findall('joint'):
        joints.append(_joint(element, masses, source))
    _check_tree(joints, masses, source)
    return UrdfTree(joints=tuple(joints), masses=masses, bodies=frozenset(bodies))


def _check_tree(joints, links, source):
    """Refuse two joints of one name, a link with two parents, and anything but one root."""
    names, parent_of = set(), {}
    for joint in joints:
        if joint.name in names:
            raise UrdfError(source, f'two joints are named {excerpt(joint.name)}')
        names.add(joint.name)
        if joint.child in parent_of:
            raise UrdfError(source, f'link {excerpt(joint.child)} is the child of two joints, '
                                    f'{excerpt(parent_of[joint.child])} and '
                                    f'{excerpt(joint.name)}')
        parent_of[joint.child] = joint.name
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        raise UrdfError(source, f'the links must form one tree; its roots (links no joint has '
                                f'as child): {excerpt(roots)}')


def _name(element, source, what):
    name = element.get('name')
    if not name:
        raise UrdfError(source, f'a <{what}> has no name')
    return name


def _joint(element, links, source):
    name = _name(element, source, 'joint')
    where = f'joint {excerpt(name)}'
    kind = element.get('type')
    if kind not in JOINT_TYPES:
        raise UrdfError(source, f'{where} has type {excerpt(kind)}; a URDF joint is one of '
                                f'{", ".join(JOINT_TYPES)}')
    ends = []
    for end in ('parent', 'child'):
        tag = element.find(end)
        link = None if tag is None else tag.get('link')
        if link is None:
            raise UrdfError(source, f'{where} has no <{end} link="..."/>')
        if link not in links:
            raise UrdfError(source, f'{where}: its {end} link {excerpt(link)} is not a <link> '
                                    'of the URDF')
        ends.append(link)
    _numbers(element.find('origin'), ('xyz', 'rpy'), 3, where, source)
    _numbers(element.find('axis'), ('xyz',), 3, where, source)
    limit = element.find('limit')
    if kind in _LIMITED_TYPES:
        if limit is None:
            raise UrdfError(source, f'{where} is {kind} and has no <limit> (URDF requires one)')
        _numbers(limit, ('effort', 'velocity'), 1, where, source, required=True)
    _numbers(limit, ('lower', 'upper'), 1, where, source)
    _numbers(element.find('dynamics'), ('damping', 'friction'), 1, where, source)
    return UrdfJoint(name, kind, *ends)


def _numbers(element, attributes, count, where, source, required=False):
    """Check that ``element``'s ``attributes`` hold ``count`` numbers each (absent: if allowed)."""
    if element is None:
        return
    for attribute in attributes:
        value = element.get(attribute)
        if value is None and not required:
            continue
        try:
            numbers = [float(v) for v in value.split()]
        except (AttributeError, ValueError):             # None: the attribute is missing
            numbers = []
        if len(numbers) != count:
            plural = '' if count == 1 else 's'
            raise UrdfError(source, f'{where}: <{element.tag} {attribute}="..."> needs '
                                    f'{count} number{plural}, got {excerpt(value)}')


def _mass(link, where, source):
    inertial = link.find('inertial')
    if inertial is None:
        return None
    _numbers(inertial.find('origin'), ('xyz', 'rpy'), 3, where, source)
    _numbers(inertial.find('mass'), ('value',), 1, where, source, required=True)
    _numbers(inertial.find('inertia'), _INERTIA, 1, where, source, required=True)
    for tag in ('mass', 'inertia'):
        if inertial.find(tag) is None:
            raise UrdfError(source, f'{where}: <inertial> has no <{tag}> (URDF requires one)')
    return float(inertial.find('mass').get('value'))
