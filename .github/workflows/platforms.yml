# SPDX-License-Identifier: GPL-3.0-or-later
# The checks of docs/platforms.md that cannot run on the project's Debian machines: the Windows and macOS builds
# on real Windows and macOS. Written for GitHub's hosted runners; it has NOT been run (the project's machines
# reach only PyPI and Debian's mirror). What it does:
#   1. build (Debian 12 container): scripts/setup.sh, scripts/build_platforms.sh and scripts/build_extensions.py,
#      exactly as on the project's machines; uploads the three zips and the cross-built test programs.
#   2. per platform (windows-latest x64, macos-14 arm64, macos-15-intel x64): downloads official Blender 4.2 LTS and
#      the newest 5.x, installs that platform's zip as an extension, runs the artist's whole path
#      (blender_tests/test_addon_artist.py) headless with the zip's own native module (from its wheel), and runs
#      the core's GoogleTest programs natively; on macOS also that sound-device input asks for PortAudio by name
#      and then loads Homebrew's. (test_addon_install.py checks the Linux zip's own layout and
#      tools, ldd and /proc, so it stays on Linux.)
name: platforms

on:
  workflow_dispatch:
  push:
    branches: [main]

env:
  BLENDER_42: "4.2.23"
  BLENDER_5: "5.3.1"

jobs:
  build:
    runs-on: ubuntu-latest
    container: debian:12
    steps:
      - run: apt-get update && apt-get install -y git sudo python3 ca-certificates
      - uses: actions/checkout@v4
      - name: Build Linux, Windows and macOS
        run: |
          scripts/setup.sh build
          scripts/build_platforms.sh --build-dir build
          python3 scripts/build_extensions.py --build build --skip-linux --out-dir dist
      - name: Collect the test programs
        run: |
          for p in windows-x64 macos-arm64 macos-x64; do
            mkdir -p "tests-$p"
            cp build/platforms/$p/build/native/tests/test_* "tests-$p/" 2>/dev/null || true
            cp build/platforms/$p/deps/bin/*.dll build/platforms/$p/deps/lib/*.dylib "tests-$p/" 2>/dev/null || true
          done
      - uses: actions/upload-artifact@v4
        with:
          name: zips
          path: dist/*.zip
      - uses: actions/upload-artifact@v4
        with:
          name: tests
          path: tests-*

  windows:
    needs: build
    runs-on: windows-latest
    strategy:
      matrix:
        blender: ["4.2.23", "5.3.1"]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/download-artifact@v4
      - name: Blender ${{ matrix.blender }}
        shell: pwsh
        run: |
          $v = "${{ matrix.blender }}"; $series = $v.Substring(0, $v.LastIndexOf('.'))
          Invoke-WebRequest "https://download.blender.org/release/Blender$series/blender-$v-windows-x64.zip" -OutFile blender.zip
          Expand-Archive blender.zip -DestinationPath .
          "BLENDER=$PWD\blender-$v-windows-x64\blender.exe" | Out-File -FilePath $env:GITHUB_ENV -Append
      - name: The artist's path on the Windows zip
        shell: pwsh
        run: |
          $zip = (Get-ChildItem zips\*windows_x64.zip).FullName
          $env:COVERBAL_ADDON_ZIP = $zip
          $py = (Get-ChildItem "$(Split-Path $env:BLENDER)\*\python\bin\python.exe").FullName
          & $py blender_tests/run.py --blender $env:BLENDER blender_tests/test_addon_artist.py
      - name: Native tests
        shell: pwsh
        env:
          COVERBAL_SOURCE_DIR: ${{ github.workspace }}  # the demo model and README the CLI tests read
        run: |
          cd tests\tests-windows-x64
          Get-ChildItem test_*.exe | ForEach-Object { & $_.FullName --gtest_brief=1; if ($LASTEXITCODE) { exit 1 } }

  macos:
    needs: build
    strategy:
      matrix:
        runner: [macos-14, macos-15-intel]
        blender: ["4.2.23", "5.3.1"]
    runs-on: ${{ matrix.runner }}
    steps:
      - uses: actions/checkout@v4
      - uses: actions/download-artifact@v4
      - name: Blender ${{ matrix.blender }}
        run: |
          v=${{ matrix.blender }}; series=${v%.*}
          arch=$([ "$(uname -m)" = arm64 ] && echo arm64 || echo x64)
          curl -fLo blender.dmg "https://download.blender.org/release/Blender$series/blender-$v-macos-$arch.dmg"
          hdiutil attach blender.dmg -mountpoint /Volumes/Blender
          cp -R /Volumes/Blender/Blender.app .
          echo "BLENDER=$PWD/Blender.app/Contents/MacOS/Blender" >> "$GITHUB_ENV"
          echo "ZIP_PLATFORM=macos_$arch" >> "$GITHUB_ENV"
          echo "TESTS=tests/tests-macos-$arch" >> "$GITHUB_ENV"
      - name: The artist's path on the macOS zip
        run: |
          export COVERBAL_ADDON_ZIP="$(ls "$PWD"/zips/*"$ZIP_PLATFORM".zip)"
          py="$(ls "$PWD"/Blender.app/Contents/Resources/*/python/bin/python3*)"
          "$py" blender_tests/run.py --blender "$BLENDER" blender_tests/test_addon_artist.py
      - name: Sound-device input loads the PortAudio an artist installs (Homebrew's)
        run: |
          py="$(ls "$PWD"/Blender.app/Contents/Resources/*/python/bin/python3.* | grep -E 'python3\.[0-9]+$' | head -1)"
          tag="$("$py" -c 'import sys; print("cp%d%d" % sys.version_info[:2])')"
          unzip -o -q "$(ls "$PWD"/zips/*"$ZIP_PLATFORM".zip)" "wheels/*-$tag-*" -d wheel
          unzip -o -q wheel/wheels/*.whl -d wheel/module
          export PYTHONPATH="$PWD/wheel/module/coverbal_native"
          list='import _coverbal as cb; assert cb.SOUND_INPUT_BUILT; print("devices:", cb.input_devices())'
          if ! brew list portaudio >/dev/null 2>&1; then
            # Without it: the module loads, and asking for a device says what to install.
            if "$py" -c "$list" > missing.txt 2>&1; then echo "a device list without PortAudio installed"; exit 1; fi
            grep -q "brew install portaudio" missing.txt || { cat missing.txt; exit 1; }
            brew install portaudio
          fi
          "$py" -c "$list"
      - name: Native tests
        env:
          COVERBAL_SOURCE_DIR: ${{ github.workspace }}
        run: |
          cd "$TESTS"
          for t in test_*; do chmod +x "$t"; ./"$t" --gtest_brief=1; done
