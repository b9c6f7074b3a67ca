#!/usr/bin/env bash
# Regenerates the committed gRPC stubs with the pinned grpcio-tools (pip install -e '.[dev]'):
# - src/tasguard/v1/guard_pb2{.py,.pyi,_grpc.py} from ../../proto/tasguard/v1/guard.proto;
# - src/tasguard/v1/health_pb2{.py,.pyi}, the messages of the standard grpc.health.v1 protocol,
#   from proto/grpc_health/v1/health.proto (see the note in that file: it is compiled under
#   grpcio-health-checking's path so both can be imported in one process). Messages only: the
#   client calls /grpc.health.v1.Health/Check with them, without grpcio-health-checking.
# Usage: ./generate.sh [OUT_DIR]   (default: src; the freshness test passes a temp dir)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
out="${1:-$here/src}"
python="${PYTHON:-python3}"
mkdir -p "$out/tasguard/v1"
"$python" -m grpc_tools.protoc \
  -I "$here/../../proto" \
  --python_out="$out" \
  --pyi_out="$out" \
  --grpc_python_out="$out" \
  "$here/../../proto/tasguard/v1/guard.proto"
health="$(mktemp -d)"
trap 'rm -rf "$health"' EXIT
"$python" -m grpc_tools.protoc \
  -I "$here/proto" \
  --python_out="$health" \
  --pyi_out="$health" \
  "$here/proto/grpc_health/v1/health.proto"
mv "$health/grpc_health/v1/health_pb2.py" "$health/grpc_health/v1/health_pb2.pyi" "$out/tasguard/v1/"
