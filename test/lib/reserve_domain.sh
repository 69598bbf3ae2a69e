# Sourced by the shell tests: sets DOMAIN to a DDS domain no other test process holds, using the
# runtime's lock files (magpie/runtime/domain.hpp: /tmp/magpie_dds_domain_<N>.lock, flock), and
# keeps the lock for the life of the sourcing shell. Exits 1 if every domain is taken.
DOMAIN=""
for _d in $(seq 100 232); do
  exec {_magpie_lock}> "${TMPDIR:-/tmp}/magpie_dds_domain_$_d.lock"
  if flock -n "$_magpie_lock"; then DOMAIN=$_d; break; fi
  exec {_magpie_lock}>&-
done
if [[ -z "$DOMAIN" ]]; then
  echo "no free DDS domain in 100..232 (every lock file is held)"
  exit 1
fi
