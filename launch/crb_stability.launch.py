"""Launch monitor_node, and sim_node for the demo, with one parameters file (a real ROS 2)."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    """
    Return monitor_node (and sim_node with ``start_sim``), reading ``params_file``.

    In ``namespace``; ``use_sim_time`` for a bag replayed with ``--clock``; ``joint_states``
    remaps the joint-state topic of both (the robot driver's, e.g. ``/arm/joint_states``).
    """
    default_params = os.path.join(get_package_share_directory('crb_stability'), 'config',
                                  'crb15000.yaml')
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    use_sim_time = ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)
    remappings = [('joint_states', LaunchConfiguration('joint_states'))]
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameters file for both nodes'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the nodes and their topics'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='take time from /clock (a bag played with --clock)'),
        # A real arm has its own joint states: a simulator beside it would publish a second
        # arm on the same topic. The demo asks for it.
        DeclareLaunchArgument('start_sim', default_value='false',
                              description='also start sim_node (the demo: start_sim:=true)'),
        DeclareLaunchArgument('joint_states', default_value='joint_states',
                              description='the joint-state topic (remapped for both nodes)'),
        Node(package='crb_stability', executable='sim_node', namespace=namespace,
             parameters=[params_file, {'use_sim_time': use_sim_time}],
             remappings=remappings, output='screen',
             condition=IfCondition(LaunchConfiguration('start_sim'))),
        Node(package='crb_stability', executable='monitor_node', namespace=namespace,
             parameters=[params_file, {'use_sim_time': use_sim_time}],
             remappings=remappings, output='screen'),
    ])
