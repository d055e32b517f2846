# rosdep rules for keys the public rosdep index lacks. Use with:
#   echo "yaml file://$PWD/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-lwr-hybrid-control.list
#   rosdep update && rosdep install --from-paths . --ignore-src -y
python3-mujoco:
  debian:
    pip:
      packages: [mujoco==4.0.1]
  ubuntu:
    pip:
      packages: [mujoco==4.0.1]
# the experiments' MCAP writer and the live view (Foxglove SDK)
python3-foxglove-sdk:
  debian:
    pip:
      packages: [foxglove-sdk==0.30.3]
  ubuntu:
    pip:
      packages: [foxglove-sdk==0.30.3]
