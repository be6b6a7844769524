#!/usr/bin/env bash
# Installs the pinned Khronos glTF-Validator (npm registry, package-lock.json) into scripts/gltf-validator,
# for the glTF export test in tests/animate.rs. Needs Node.js and npm.
set -euo pipefail
cd "$(dirname "$0")/gltf-validator"
if [ -d node_modules/gltf-validator ]; then
    echo "gltf-validator is installed"
    exit 0
fi
npm ci --no-audit --no-fund --loglevel=error
echo "installed gltf-validator $(node -p "require('gltf-validator/package.json').version")"
