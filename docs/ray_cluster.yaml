# A Ray cluster for walksim sweeps on machines you can reach by SSH (Ray's "local" provider):
#
#   ray up docs/ray_cluster.yaml           # installs walksim on every node, starts Ray
#   ray attach docs/ray_cluster.yaml       # a shell on the head, then:
#   walksim sweep push_lateral --formulations fixed,l2,l1,linf --directions 8 --phases 0.25,0.5 \
#       --steps 3,5,7 --backend ray --address auto --out frontier
#   ray rsync-down docs/ray_cluster.yaml '~/frontier.*' .
#   ray down docs/ray_cluster.yaml
#
# Fill in the addresses and the SSH user. Every node gets the same walksim (this checkout, copied
# by file_mounts, installed with the extra ray into ~/walksim-venv; the install compiles its kernels
# ahead of time, and the `walksim run` line checks that the node runs one scenario). The sweep runs on
# the head: its journal and outputs are written there; --rerun-dir/--video-dir/--plot-dir are
# written by the node that ran the kept run, so point them at a directory every node shares.
# A cloud provider (aws, gcp, azure) or KubeRay works the same way: what walksim needs is the
# install of setup_commands on every node. This file follows Ray's cluster
# launcher reference (ray 2.61); it was not run against real machines here (no SSH hosts): the
# two-node cluster of tests/test_ray.py is started by hand with the same ray start commands.
cluster_name: walksim

provider:
  type: local
  head_ip: 192.168.1.10
  worker_ips: [192.168.1.11, 192.168.1.12]

auth:
  ssh_user: walksim
  ssh_private_key: ~/.ssh/id_ed25519

min_workers: 2
max_workers: 2
upscaling_speed: 1.0
idle_timeout_minutes: 5

file_mounts:
  ~/walksim: .

setup_commands:
  - python3 -m venv ~/walksim-venv
  - ~/walksim-venv/bin/pip install --quiet -e '~/walksim[ray]'
  - ~/walksim-venv/bin/walksim run push_lateral --formulation l1 > /dev/null  # the node runs a scenario
  - grep -q walksim-venv ~/.bashrc || echo 'export PATH=~/walksim-venv/bin:$PATH' >> ~/.bashrc

head_start_ray_commands:
  - ~/walksim-venv/bin/ray stop
  - ~/walksim-venv/bin/ray start --head --port=6379 --autoscaling-config=~/ray_bootstrap_config.yaml

worker_start_ray_commands:
  - ~/walksim-venv/bin/ray stop
  - ~/walksim-venv/bin/ray start --address=$RAY_HEAD_IP:6379
