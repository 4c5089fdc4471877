#!/usr/bin/env bash
# Sets up a real Blender for the tests/blender tier: Debian trixie's `blender` 4.3.2 (system
# Python 3.13, numpy 2.2) in a chroot at .blender/root, with Xvfb for a window. No JAX is
# installed there: the tier installs the official zip, whose cp313 wheels bring it, as a user's
# Blender would. Run as root (`make blender`). A stamp makes a second run return at once; a
# failed run resumes at the step that failed. Nothing stays mounted: every command inside the
# chroot runs in its own mount namespace (`unshare --mount`), whose bind mounts vanish with it.
#
#   bash tools/setup_blender.sh          set up (or check the stamp and return)
#   bash tools/setup_blender.sh --force  set up again from scratch
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BASE="$REPO/.blender"
ROOT="$BASE/root"
SUITE=trixie

# numpy is Debian's (python3-numpy): Blender's numpy, which the extension does not bundle.
APT_PACKAGES=(blender python3-numpy xvfb xauth x11-apps)
# Where earlier versions of this script installed JAX 0.7.2 for Debian's Blender; emptied, so
# that the only JAX in the chroot is the one the installed zip brings.
SITE=/usr/local/lib/python3.13/dist-packages

# The stamp names everything that decides the result, so editing the packages sets up again.
STAMP="$BASE/ready-$(printf '%s\n' "$SUITE" "${APT_PACKAGES[*]}" no-pip-wheels | sha1sum | cut -c1-12)"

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

if [[ -d "$ROOT$SITE" && -n "$(ls -A "$ROOT$SITE")" ]]; then
  step "removing the JAX that an earlier set-up installed into the chroot's $SITE"
  rm -rf "$ROOT$SITE" "$BASE/wheels-cp313" "$BASE"/done-wheels-*
  mkdir -p "$ROOT$SITE"
  done_step
fi

step "smoke test: Blender's version, Python and numpy, and no JAX of its own"
smoke="$(in_root blender -b --factory-startup --python-exit-code 1 --python-expr \
  'import sys, importlib.util, bpy, numpy; assert importlib.util.find_spec("jax") is None, "a JAX outside the zip"; print("smoke:", bpy.app.version_string, "python", sys.version.split()[0], "numpy", numpy.__version__)' \
  2>&1)" || { echo "$smoke" >&2; echo "setup_blender: smoke test failed" >&2; exit 1; }
grep '^smoke:' <<<"$smoke"
done_step

touch "$STAMP"
echo "== setup_blender: ready in $((SECONDS - total_start)) s ($(du -sh "$ROOT" | cut -f1) in $ROOT)"
