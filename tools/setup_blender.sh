#!/usr/bin/env bash
# Sets up a real Blender for the tests/blender tier: Debian trixie's `blender` 4.3.2 (system
# Python 3.13, numpy 2.2) in a chroot at .blender/root, with Xvfb for a window and JAX installed
# offline from wheels that the host's pip downloads (pip inside the chroot cannot reach the
# index). Run as root (`make blender`). A stamp makes a second run return at once; a failed run
# resumes at the step that failed. Nothing stays mounted: every command inside the chroot runs in
# its own mount namespace (`unshare --mount`), whose bind mounts vanish with it.
#
#   bash tools/setup_blender.sh          set up (or check the stamp and return)
#   bash tools/setup_blender.sh --force  set up again from scratch
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BASE="$REPO/.blender"
ROOT="$BASE/root"
WHEELS="$BASE/wheels-cp313"
SUITE=trixie

# The chroot's JAX. Debian's Blender runs on Python 3.13 with numpy 2.2, so it needs JAX 0.7.2 or
# newer (0.7.2 is the first with cp313 wheels built for numpy 2); stay as close as that allows to
# the 0.7.1 that the extension bundles for official Blender, and to the rest of its wheels.
# numpy is Debian's (python3-numpy), so it is not among these.
PIP_PINS=(jax==0.7.2 jaxlib==0.7.2 optax==0.2.9 ml_dtypes==0.5.4 opt_einsum==3.4.0
  scipy==1.17.1 absl-py==2.5.1 flatbuffers==26.12.11)
APT_PACKAGES=(blender python3-numpy xvfb xauth x11-apps)
# Done once per set of pins: a changed pin downloads and installs the wheels again.
WHEELS_STAMP="$BASE/done-wheels-$(printf '%s\n' "${PIP_PINS[@]}" | sha1sum | cut -c1-12)"
SITE=/usr/local/lib/python3.13/dist-packages

# The stamp names everything that decides the result, so editing a pin sets up again.
STAMP="$BASE/ready-$(printf '%s\n' "$SUITE" "${APT_PACKAGES[*]}" "${PIP_PINS[*]}" | sha1sum | cut -c1-12)"

if [[ "${1:-}" != "--force" && -f "$STAMP" ]]; then
  echo "setup_blender: ready ($ROOT; stamp $(basename "$STAMP"))"
  exit 0
fi

if [[ $EUID -ne 0 ]]; then
  echo "setup_blender: needs root (debootstrap, chroot, mount namespaces)" >&2
  exit 1
fi

step_start=0
step() { step_start=$SECONDS; echo "== setup_blender: $*"; }
done_step() { echo "   ... $((SECONDS - step_start)) s"; }
total_start=$SECONDS

# Runs a command inside the chroot in a private mount namespace, so /proc, /sys and /dev are
# mounted only for as long as the command runs, and only for it.
in_root() {
  unshare --mount --propagation private -- /bin/sh -euc '
    root=$1; shift
    mount -t proc proc "$root/proc"
    mount --rbind /sys "$root/sys"
    mount --rbind /dev "$root/dev"
    exec chroot "$root" /usr/bin/env -i HOME=/root LANG=C.UTF-8 TERM=dumb \
      DEBIAN_FRONTEND=noninteractive PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
      "$@"
  ' sh "$ROOT" "$@"
}

# The Debian mirror the host's apt already uses, read from its sources at run time (deb822
# `.sources` files or one-line `.list` files); the first non-security entry wins.
host_mirror() {
  local files=() f
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
    [[ -f "$f" ]] && files+=("$f")
  done
  {
    awk 'tolower($1) == "uris:" { for (i = 2; i <= NF; i++) print $i }' "${files[@]}"
    awk '$1 == "deb" { for (i = 2; i <= NF; i++) if ($i ~ /^[a-z+]+:\/\//) { print $i; break } }' "${files[@]}"
  } | grep -v -e security -e '^cdrom:' | grep '/debian/\?$' | head -n 1
}

# A mount left under the root (from something other than this script) would make `rm -rf`
# reach into the host, so refuse rather than delete.
assert_nothing_mounted() {
  if awk -v r="$ROOT" 'index($2, r) == 1 { found = 1 } END { exit !found }' /proc/self/mounts; then
    echo "setup_blender: something is mounted under $ROOT; unmount it first" >&2
    exit 1
  fi
}

mkdir -p "$BASE"
rm -f "$BASE"/ready-*
if [[ "${1:-}" == "--force" ]]; then
  assert_nothing_mounted
  rm -rf "$ROOT" "$BASE"/done-*
fi

if ! command -v debootstrap >/dev/null; then
  step "installing debootstrap on the host"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends debootstrap >/dev/null
  done_step
fi

if [[ ! -f "$BASE/done-debootstrap" ]]; then
  mirror="$(host_mirror)"
  if [[ -z "$mirror" ]]; then
    echo "setup_blender: no Debian mirror found in the host's apt sources" >&2
    exit 1
  fi
  step "debootstrap $SUITE (minbase) from the host's Debian mirror"
  # A half-made root from an interrupted run cannot be resumed reliably: start it again.
  assert_nothing_mounted
  rm -rf "$ROOT"
  debootstrap --variant=minbase "$SUITE" "$ROOT" "$mirror" >"$BASE/debootstrap.log" 2>&1 || {
    tail -n 30 "$BASE/debootstrap.log" >&2
    exit 1
  }
  # Blender warns on every start without /etc/mtab.
  ln -sf ../proc/self/mounts "$ROOT/etc/mtab"
  touch "$BASE/done-debootstrap"
  done_step
fi

# Name resolution inside the chroot is the host's.
cp -L /etc/resolv.conf "$ROOT/etc/resolv.conf"

if [[ ! -f "$BASE/done-apt" ]]; then
  step "apt-get install ${APT_PACKAGES[*]} (no recommends) in the chroot"
  in_root apt-get update -qq
  in_root apt-get install -y -qq --no-install-recommends "${APT_PACKAGES[@]}" >"$BASE/apt.log" 2>&1 || {
    tail -n 30 "$BASE/apt.log" >&2
    exit 1
  }
  in_root apt-get clean
  touch "$BASE/done-apt"
  done_step
fi

if [[ ! -f "$WHEELS_STAMP" ]]; then
  step "downloading cp313 wheels with the host's pip: ${PIP_PINS[*]}"
  host_python="$(command -v python3.11 || command -v python3)"
  mkdir -p "$WHEELS"
  "$host_python" -m pip download -q --disable-pip-version-check --no-deps --only-binary=:all: \
    --python-version 3.13 --implementation cp --abi cp313 \
    --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 \
    --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 \
    -d "$WHEELS" "${PIP_PINS[@]}"
  done_step

  step "installing them offline into the chroot's $SITE"
  rm -rf "$ROOT$SITE"
  mkdir -p "$ROOT$SITE"
  # The host's pip only unpacks here (--target, --no-deps, no byte-compiling with the host's
  # Python 3.11); the wheels were chosen for the chroot's Python above.
  "$host_python" -m pip install -q --disable-pip-version-check --root-user-action=ignore --no-index --find-links "$WHEELS" \
    --no-deps --no-compile --only-binary=:all: \
    --python-version 3.13 --implementation cp --abi cp313 \
    --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 \
    --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 \
    --target "$ROOT$SITE" "${PIP_PINS[@]}"
  touch "$WHEELS_STAMP"
  done_step
fi

step "smoke test: Blender's version, and JAX inside Blender"
smoke="$(in_root blender -b --factory-startup --python-exit-code 1 --python-expr \
  'import sys, bpy, numpy, jax, optax; print("smoke:", bpy.app.version_string, "python", sys.version.split()[0], "numpy", numpy.__version__, "jax", jax.__version__, float(jax.numpy.ones(3).sum()))' \
  2>&1)" || { echo "$smoke" >&2; echo "setup_blender: smoke test failed" >&2; exit 1; }
grep '^smoke:' <<<"$smoke"
done_step

touch "$STAMP"
echo "== setup_blender: ready in $((SECONDS - total_start)) s ($(du -sh "$ROOT" | cut -f1) in $ROOT)"
