#!/usr/bin/env bash
# Checks the README's two commands on a fresh Debian 13 (trixie) or 12 (bookworm) from a Debian 12 or 13 machine:
# makes a minimal root of that release with debootstrap (Debian's package), puts a fresh clone of this checkout's
# HEAD and a read-only view of ../shared beside it, and runs scripts/demo.sh then scripts/test.sh inside it as a
# newcomer would (root, a clean environment, nothing installed but what the scripts install themselves).
#   scripts/debian_root.sh [--suite trixie|bookworm] [ROOT_DIR] [--demo-only]
#     --suite      the Debian release (default trixie, Debian 13)
#     ROOT_DIR     where the root is made (default: build-<suite>/root); an existing root is reused (delete it to
#                  start anew: the packages the scripts installed in it stay otherwise)
#     --demo-only  run scripts/demo.sh only
# Prints each command's wall time and exit code; exits 1 if either failed. Needs root (chroot, mounts).
# SPDX-License-Identifier: GPL-3.0-or-later
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
suite=trixie
root_dir=""
demo_only=0
while (($#)); do
  case "$1" in
    --suite) suite="${2:?--suite needs trixie or bookworm}"; shift ;;
    --demo-only) demo_only=1 ;;
    -*) echo "debian_root: unknown option $1" >&2; exit 2 ;;
    *) root_dir="$1" ;;
  esac
  shift
done
case "$suite" in trixie|bookworm) ;; *) echo "debian_root: --suite is trixie or bookworm, not $suite" >&2; exit 2 ;; esac
root_dir="${root_dir:-$here/build-$suite/root}"
[[ $(id -u) -eq 0 ]] || { echo "debian_root: needs root (debootstrap, chroot and mounts)" >&2; exit 1; }
shared="$(cd "$here/.." && pwd)/shared"
[[ -d "$shared" ]] || echo "debian_root: no $shared beside the checkout: tests that need it will skip" >&2

if ! command -v debootstrap >/dev/null; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends debootstrap \
    || exit 1
fi
mirror="$("$here/scripts/python_headers.sh" --mirror)" || exit 1

mounted=()
cleanup() {
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do umount -l "${mounted[$i]}" 2>/dev/null; done
}
trap cleanup EXIT
bind() {  # bind SOURCE TARGET [ro]
  mkdir -p "$2"
  mount --bind "$1" "$2" || return 1
  mounted+=("$2")
  [[ "${3:-}" == ro ]] && { mount -o remount,bind,ro "$2" || return 1; }
  return 0
}

start=$SECONDS
if [[ ! -x "$root_dir/usr/bin/apt-get" ]]; then
  echo "debian_root: debootstrap --variant=minbase $suite $root_dir ($mirror)"
  mkdir -p "$root_dir"
  debootstrap --variant=minbase "$suite" "$root_dir" "$mirror" > "$root_dir.debootstrap.log" 2>&1 \
    || { tail -20 "$root_dir.debootstrap.log"; exit 1; }
  echo "debian_root: root made in $((SECONDS - start)) s"
fi
# This machine's way to the package registries goes with it: name resolution and the certificate authorities it
# trusts (machines of this kind reach PyPI through them), as a new machine of the kind would have them.
cp -L /etc/resolv.conf "$root_dir/etc/resolv.conf" 2>/dev/null || true
if [[ -d /usr/local/share/ca-certificates ]]; then
  mkdir -p "$root_dir/usr/local/share/ca-certificates"
  cp -L /usr/local/share/ca-certificates/* "$root_dir/usr/local/share/ca-certificates/" 2>/dev/null || true
fi
if [[ -f /etc/ssl/certs/ca-certificates.crt ]]; then
  mkdir -p "$root_dir/etc/ssl/certs"
  cp -L /etc/ssl/certs/ca-certificates.crt "$root_dir/etc/ssl/certs/ca-certificates.crt"
fi
mkdir -p "$root_dir/proc" "$root_dir/sys" "$root_dir/dev"
mount -t proc proc "$root_dir/proc" && mounted+=("$root_dir/proc")
bind /sys "$root_dir/sys" && bind /dev "$root_dir/dev" && bind /dev/pts "$root_dir/dev/pts" || exit 1
mkdir -p "$root_dir/dev/shm" && mount -t tmpfs tmpfs "$root_dir/dev/shm" && mounted+=("$root_dir/dev/shm")
# A newcomer's layout inside the root: the clone and shared/ side by side in their home.
home_in_root=/home/newcomer
[[ -d "$shared" ]] && { bind "$shared" "$root_dir$home_in_root/shared" ro || exit 1; }

# A fresh clone of HEAD, as CI checks it out.
clone="$root_dir$home_in_root/coverbal"
rm -rf "$clone"
git clone -q "$here" "$clone" || exit 1
git -C "$clone" checkout -q "$(git -C "$here" rev-parse HEAD)" || exit 1

# The machine's own settings for reaching the registries (certificates, pip's timeouts), nothing else.
machine_env=()
for v in PIP_CERT PIP_DEFAULT_TIMEOUT PIP_DISABLE_PIP_VERSION_CHECK SSL_CERT_FILE SSL_CERT_DIR REQUESTS_CA_BUNDLE \
         CURL_CA_BUNDLE NODE_EXTRA_CA_CERTS http_proxy https_proxy HTTP_PROXY HTTPS_PROXY no_proxy NO_PROXY; do
  [[ -n "${!v:-}" ]] && machine_env+=("$v=${!v}")
done
in_root() {  # in_root LOG CMD...: as a newcomer's shell, a clean environment
  local log="$1"; shift
  chroot "$root_dir" /usr/bin/env -i HOME="$home_in_root" PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 TERM=dumb "${machine_env[@]}" bash -c 'cd "$0" && "$@"' "$home_in_root/coverbal" "$@" > "$log" 2>&1
}
status=0
run() {  # run NAME CMD...
  local name="$1"; shift
  local t=$SECONDS log="$root_dir.$name.log"
  echo "debian_root: $name ..."
  in_root "$log" "$@"
  local rc=$?
  echo "debian_root: $name exit $rc in $((SECONDS - t)) s (log: $log)"
  tail -12 "$log"
  ((rc == 0)) || status=1
}
run demo scripts/demo.sh
((demo_only)) || run test scripts/test.sh
echo "debian_root: $suite: done in $((SECONDS - start)) s, $( ((status == 0)) && echo "both commands passed" || echo FAILED)"
exit $status
