# Zero to JupyterHub (the JupyterHub Helm chart) values for a class using the scara_lab course.
# Sizes from docs/teaching/jupyterhub.md: a kernel of notebook 06 peaks at 145 MB (make bench),
# a user's Jupyter server uses about 90 MB, a student keeps about two notebooks open.
singleuser:
  image:
    # Built from this repository by repo2docker (it reads binder/) and pushed to your registry.
    name: scara-lab
    tag: course
  defaultUrl: /lab/tree/notebooks/00_introduction.ipynb
  memory:
    guarantee: 512M
    limit: 1G
  cpu:
    guarantee: 0.1
    limit: 1
  storage:
    capacity: 1Gi
  extraFiles:
    # Idle kernels are shut down after 20 minutes (each holds up to about 145 MB).
    kernel-culling:
      mountPath: /etc/jupyter/jupyter_server_config.json
      data:
        MappingKernelManager:
          cull_idle_timeout: 1200
          cull_interval: 300
cull:
  enabled: true
  timeout: 3600     # an idle server is stopped after an hour
  every: 600
