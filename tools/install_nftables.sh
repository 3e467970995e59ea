#!/usr/bin/env bash
# Install Debian's nftables (the `nft` command) for ./fly --hosts netns and its tests.
# Called by payload_bringup/hosts.py when nft is missing, and by .ci/run when root.
set -euo pipefail
if command -v nft >/dev/null 2>&1; then exit 0; fi
if [ "$(id -u)" -ne 0 ]; then
  echo "install_nftables: not root: cannot install nftables (apt-get install nftables)" >&2
  exit 1
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "install_nftables: no apt-get on this machine: install nftables by hand" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get install -y --no-install-recommends nftables >/dev/null 2>&1 || {
  apt-get update >/dev/null && apt-get install -y --no-install-recommends nftables >/dev/null; }
command -v nft >/dev/null
