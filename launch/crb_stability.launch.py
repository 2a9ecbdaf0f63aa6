"""Launch sim_node and monitor_node with one parameters file (a real ROS 2 install)."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return sim_node + monitor_node, both reading ``params_file``, in ``namespace``."""
    default_params = os.path.join(get_package_share_directory('crb_stability'), 'config',
                                  'crb15000.yaml')
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameters file for both nodes'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the nodes and their topics'),
        Node(package='crb_stability', executable='sim_node', namespace=namespace,
             parameters=[params_file], output='screen'),
        Node(package='crb_stability', executable='monitor_node', namespace=namespace,
             parameters=[params_file], output='screen'),
    ])
