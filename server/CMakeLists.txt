# The render server (ivie-server).
