# hilstation protocol, C side.
#
#   make test         host build with -fsanitize=address,undefined: shared vectors + random-stream + filter chain
#   make random-stream  the decoder fed random and corrupted streams (seeded): no false accept, no crash
#   make fuzz [FUZZ_SECONDS=600]  libFuzzer (clang, ASan, UBSan) on each target in fuzz/ for that long, from the
#                     committed corpus (fuzz/corpus/TARGET, read only); new inputs go to $(BUILD)/fuzz/new/TARGET
#   make fuzz-smoke [FUZZ_RUNS=2000]  the bounded run the test suite does: the corpus, then FUZZ_RUNS inputs each
#   make fuzz-merge   adds what $(BUILD)/fuzz/new found to fuzz/corpus, minimised (-merge=1: only new coverage)
#   make fuzz-coverage  line coverage (llvm-cov) of the code each target reaches from the committed corpus
#   make decode-dump  $(BUILD)/decode_dump: files decoded as the firmware does, printed as JSON (tests/test_fuzz.py)
#   make arm-size     Cortex-M3 build (arm-none-eabi-gcc -mcpu=cortex-m3 -mthumb -Os), prints code size
#   make fw-host      the firmware core (fw/) as a device on a pty: $(BUILD)/hs_fw_host
#   make fw-test      firmware core unit tests (tests/test_fw.c) under ASan/UBSan
#   make fw-arm-size  the firmware core + codec + filter linked for the LPC1768 (Cortex-M3): flash/RAM/stack
#   make lpc1768-bin  $(BUILD)/hs_fw_lpc1768.bin, the image to copy onto the mbed LPC1768's USB drive
#   make lpc1768-emu-run [SENSORS=records.bin]  that very .bin on the emulated LPC1768 (hilstation emu), UART0
#                     on a pty; make emu-models builds the sensor models it reads
#   make qemu-elf     the same core for QEMU's mps2-an385 (emulated Cortex-M3): $(BUILD)/fwarm/hs_fw_mps2.elf
#   make qemu-run [SENSORS=records.bin]  runs it in qemu-system-arm with its UART on a pty
#   make drivers-test the ITG-3200 and ADXL345 drivers (fw/drivers/) against register-level sensor models
#   make drivers-arm-size  the same drivers compiled for the Cortex-M3: code size, deepest stack frame
#   make FW_DEFAULTS=defaults.h ...   force-includes the header into every fw/codec/param source, so its
#                     HS_DEFAULT_<NAME>_BITS macros replace the compiled-in parameter defaults
#   make BUILD=dir    put objects and binaries in dir (default: build/)
#
# pytest (tests/test_c_codec.py) drives these targets; they also work by hand.

BUILD ?= build
PYTHON ?= python3
FUZZ_SEED ?= 1
FUZZ_BYTES ?= 1000000
FUZZ_SECONDS ?= 600
FUZZ_RUNS ?= 2000
CLANG ?= clang

CODEC_SRC := c/hs_bytes.c c/hs_cobs.c c/hs_crc32.c c/hs_frame.c c/hs_messages.c c/hs_params.c c/hs_schema.c
FILTER_SRC := c/hs_filter.c
CODEC_HDR := $(wildcard c/*.h)
WARN := -std=c99 -Wall -Wextra -Werror -Wpedantic -Wshadow -Wconversion -Wstrict-prototypes
SAN := -g -O1 -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

CC ?= gcc
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_OBJCOPY ?= arm-none-eabi-objcopy
comma := ,
ARM_FLAGS := -mcpu=cortex-m3 -mthumb -Os -ffunction-sections -fdata-sections -fstack-usage

.PHONY: emu-models lpc1768-emu-run test vectors random-stream fuzz fuzz-build fuzz-smoke fuzz-merge fuzz-coverage decode-dump filter arm-size fw-host fw-test fw-arm-size lpc1768-bin qemu-elf qemu-run drivers-test \
	drivers-arm-size clean FORCE

test: vectors random-stream filter fw-test drivers-test

$(BUILD):
	mkdir -p $(BUILD)

$(BUILD)/vectors_data.c: gen/vectors_to_c.py $(wildcard vectors/*.json) messages.toml | $(BUILD)
	$(PYTHON) gen/vectors_to_c.py $@

$(BUILD)/test_vectors: tests/test_vectors.c tests/test_vectors.h $(BUILD)/vectors_data.c $(CODEC_SRC) $(CODEC_HDR)
	$(CC) -std=c99 -Wall -Wextra -Werror $(SAN) -Ic -Itests -I$(BUILD) tests/test_vectors.c $(CODEC_SRC) -o $@

$(BUILD)/fuzz_decoder: tests/fuzz_decoder.c $(CODEC_SRC) $(CODEC_HDR) | $(BUILD)
	$(CC) $(WARN) $(SAN) -Ic tests/fuzz_decoder.c $(CODEC_SRC) -o $@

# -ffp-contract=off: no fused multiply-add, so float32 rounding is the Cortex-M3 soft-float's
$(BUILD)/test_filter: tests/test_filter.c $(FILTER_SRC) c/hs_filter.h | $(BUILD)
	$(CC) $(WARN) -ffp-contract=off $(SAN) -Ic tests/test_filter.c $(FILTER_SRC) -lm -o $@

filter: $(BUILD)/test_filter
	$(BUILD)/test_filter $(wildcard vectors/filter/*.txt)

vectors: $(BUILD)/test_vectors
	$(BUILD)/test_vectors

random-stream: $(BUILD)/fuzz_decoder
	$(BUILD)/fuzz_decoder $(FUZZ_SEED) $(FUZZ_BYTES)

# -- libFuzzer (fuzz/) --------------------------------------------------------------------------------
# FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION (the name libFuzzer and OSS-Fuzz projects use): hs_frame.c then
# accepts a wrong CRC, so the fuzzer reaches the payloads. Only these two binaries are built with it; every
# firmware image and host build refuses it (fw/target/hs_main.c, fw/host/hs_fw_host.c: #error).

FUZZ_TARGETS := fuzz_frame fuzz_fw_rx
FUZZ_FLAGS := -std=c99 -Wall -Wextra -Werror -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
	-fno-omit-frame-pointer -ffp-contract=off -DFUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
FUZZ_OPTS := -print_final_stats=1 -timeout=10 -rss_limit_mb=1024 -max_len=2048
LLVM_PROFDATA ?= llvm-profdata
LLVM_COV ?= llvm-cov
FUZZ_SRC_fuzz_frame = $(CODEC_SRC)
FUZZ_SRC_fuzz_fw_rx = $(FW_SRC) $(CODEC_SRC) $(FILTER_SRC)

$(BUILD)/fuzz/fuzz_frame: fuzz/fuzz_frame.c $(CODEC_SRC) $(CODEC_HDR)
	mkdir -p $(BUILD)/fuzz
	$(CLANG) $(FUZZ_FLAGS) -Ic fuzz/fuzz_frame.c $(CODEC_SRC) -o $@

$(BUILD)/fuzz/fuzz_fw_rx: fuzz/fuzz_fw_rx.c $(FW_SRC) $(FW_HDR) $(CODEC_SRC) $(FILTER_SRC) $(CODEC_HDR)
	mkdir -p $(BUILD)/fuzz
	$(CLANG) $(FUZZ_FLAGS) -Ic -Ifw fuzz/fuzz_fw_rx.c $(FW_SRC) $(CODEC_SRC) $(FILTER_SRC) -lm -o $@

fuzz-build: $(addprefix $(BUILD)/fuzz/,$(FUZZ_TARGETS))

# the committed corpus comes second: libFuzzer writes what it finds into the first folder only
fuzz-smoke: fuzz-build
	@for t in $(FUZZ_TARGETS); do \
		mkdir -p $(BUILD)/fuzz/new/$$t $(BUILD)/fuzz/artifacts/$$t; \
		$(BUILD)/fuzz/$$t $(FUZZ_OPTS) -seed=1 -runs=$(FUZZ_RUNS) -artifact_prefix=$(BUILD)/fuzz/artifacts/$$t/ \
			$(BUILD)/fuzz/new/$$t fuzz/corpus/$$t > $(BUILD)/fuzz/$$t.log 2>&1; rc=$$?; \
		grep -E 'INITED|DONE|^Done|^stat::' $(BUILD)/fuzz/$$t.log | sed "s/^/$$t: /"; \
		if [ $$rc -ne 0 ]; then tail -n 60 $(BUILD)/fuzz/$$t.log; echo "$$t: FAILED (exit $$rc)"; exit 1; fi; \
	done

fuzz: fuzz-build
	@for t in $(FUZZ_TARGETS); do \
		mkdir -p $(BUILD)/fuzz/new/$$t $(BUILD)/fuzz/artifacts/$$t; \
		echo "$$t: $(FUZZ_SECONDS) s"; \
		$(BUILD)/fuzz/$$t $(FUZZ_OPTS) -max_total_time=$(FUZZ_SECONDS) -artifact_prefix=$(BUILD)/fuzz/artifacts/$$t/ \
			$(BUILD)/fuzz/new/$$t fuzz/corpus/$$t || exit 1; \
	done

fuzz-merge: fuzz-build
	@for t in $(FUZZ_TARGETS); do \
		$(BUILD)/fuzz/$$t -merge=1 -use_counters=0 fuzz/corpus/$$t $(BUILD)/fuzz/new/$$t || exit 1; \
	done

# line coverage of the committed corpus (source-based, no sanitizers): what the corpus reaches, per file
define fuzz_cov
	$(CLANG) -std=c99 -Wall -Wextra -Werror -g -O0 -fsanitize=fuzzer -fprofile-instr-generate -fcoverage-mapping -ffp-contract=off \
		-DFUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION -Ic -Ifw fuzz/$(1).c $(FUZZ_SRC_$(1)) -lm -o $(BUILD)/fuzz/cov/$(1)
	LLVM_PROFILE_FILE=$(BUILD)/fuzz/cov/$(1).profraw $(BUILD)/fuzz/cov/$(1) -runs=0 fuzz/corpus/$(1) \
		> $(BUILD)/fuzz/cov/$(1).log 2>&1 || { cat $(BUILD)/fuzz/cov/$(1).log; exit 1; }
	$(LLVM_PROFDATA) merge -o $(BUILD)/fuzz/cov/$(1).profdata $(BUILD)/fuzz/cov/$(1).profraw
	@echo "$(1): line coverage of fuzz/corpus/$(1)"
	@$(LLVM_COV) report $(BUILD)/fuzz/cov/$(1) -instr-profile=$(BUILD)/fuzz/cov/$(1).profdata $(FUZZ_SRC_$(1))
endef

fuzz-coverage:
	@mkdir -p $(BUILD)/fuzz/cov
	$(call fuzz_cov,fuzz_frame)
	$(call fuzz_cov,fuzz_fw_rx)

$(BUILD)/msg_json.c: gen/msg_json_to_c.py gen/protogen.py messages.toml | $(BUILD)
	$(PYTHON) gen/msg_json_to_c.py $@

$(BUILD)/decode_dump: tests/decode_dump.c $(BUILD)/msg_json.c $(CODEC_SRC) $(CODEC_HDR)
	$(CC) $(WARN) $(SAN) -Ic tests/decode_dump.c $(BUILD)/msg_json.c $(CODEC_SRC) -o $@

decode-dump: $(BUILD)/decode_dump

$(BUILD)/arm/%.o: c/%.c $(CODEC_HDR)
	mkdir -p $(BUILD)/arm
	$(ARM_CC) $(WARN) $(ARM_FLAGS) -Ic -c $< -o $@

arm-size: $(patsubst c/%.c,$(BUILD)/arm/%.o,$(CODEC_SRC) $(FILTER_SRC))
	$(ARM_SIZE) -t $^
	@# deepest single frame; the deepest call chain is hs_frame_encode_msg -> hs_frame_encode -> hs_cobs_encode
	@cat $(BUILD)/arm/*.su | awk -F'\t' '{ print "stack:", $$2, "bytes", $$1 }' | sort -k2 -n -r | head -3

# -- firmware core (fw/) ------------------------------------------------------------------------------

FW_SRC := fw/hs_fw.c fw/hs_ptable.c fw/hs_store.c
FW_HDR := $(wildcard fw/*.h)
FW_REV := $(shell git -C $(CURDIR) rev-parse --short=8 HEAD 2>/dev/null)
FW_DEFS := $(if $(FW_REV),-DHS_FW_BUILD=0x$(FW_REV)u) $(if $(FW_DEFAULTS),-include $(abspath $(FW_DEFAULTS)))
# -ffp-contract=off: no fused multiply-add, so the float32 filter rounds as on the Cortex-M3
FW_CFLAGS := $(WARN) -ffp-contract=off -Ic -Ifw -Ifw/drivers -Ifw/target -Ifw/models
ARM_FW_FLAGS := -mcpu=cortex-m3 -mthumb -Os -ffunction-sections -fdata-sections -fstack-usage
ARM_LINK := -nostartfiles --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections -Lfw/target
DRIVER_SRC := fw/drivers/hs_i2c.c fw/drivers/hs_itg3200.c fw/drivers/hs_adxl345.c
DRIVER_HDR := $(wildcard fw/drivers/*.h)
# the core on a Cortex-M3 (fw/target/hs_main.c: reset, main loop, load figures), then each board's own files
CM3_SRC := $(CODEC_SRC) $(FILTER_SRC) $(FW_SRC) fw/target/hs_main.c fw/target/hs_paper_sensors.c fw/target/cm3_boot_id.c
FW_ARM_SRC := $(CM3_SRC) fw/target/lpc1768_board.c fw/target/lpc1768_hal.c fw/target/lpc1768_i2c.c $(DRIVER_SRC)
MPS2_SRC := $(CM3_SRC) fw/target/mps2_board.c fw/target/mps2_hal.c fw/target/semihost.c $(DRIVER_SRC) \
	fw/models/sensor_models.c
QEMU ?= qemu-system-arm

# Rebuild when FW_DEFAULTS (its name or its content) or the revision changes: the stamp is rewritten only then.
$(BUILD)/fw-config.stamp: FORCE | $(BUILD)
	@echo '$(FW_DEFS) $(if $(FW_DEFAULTS),$(shell cksum < $(FW_DEFAULTS)))' > $@.new
	@cmp -s $@.new $@ && rm -f $@.new || mv $@.new $@

FORCE:

$(BUILD)/hs_fw_host: fw/host/hs_fw_host.c $(FW_SRC) $(FW_HDR) $(CODEC_SRC) $(FILTER_SRC) $(CODEC_HDR) $(BUILD)/fw-config.stamp
	$(CC) $(FW_CFLAGS) $(FW_DEFS) -O2 -g fw/host/hs_fw_host.c $(FW_SRC) $(CODEC_SRC) $(FILTER_SRC) -lm -o $@

fw-host: $(BUILD)/hs_fw_host

$(BUILD)/test_fw: tests/test_fw.c $(FW_SRC) $(FW_HDR) $(CODEC_SRC) $(FILTER_SRC) $(CODEC_HDR) $(BUILD)/fw-config.stamp
	$(CC) $(FW_CFLAGS) $(FW_DEFS) $(SAN) tests/test_fw.c $(FW_SRC) $(CODEC_SRC) $(FILTER_SRC) -lm -o $@

fw-test: $(BUILD)/test_fw
	$(BUILD)/test_fw

$(BUILD)/fwarm/%.o: %.c $(CODEC_HDR) $(FW_HDR) $(wildcard fw/drivers/*.h fw/target/*.h fw/models/*.h) $(BUILD)/fw-config.stamp
	mkdir -p $(dir $@)
	$(ARM_CC) $(FW_CFLAGS) $(FW_DEFS) $(ARM_FW_FLAGS) -c $< -o $@

$(BUILD)/fwarm/hs_fw_lpc1768.elf: $(patsubst %.c,$(BUILD)/fwarm/%.o,$(FW_ARM_SRC)) fw/target/lpc1768.ld fw/target/cm3_sections.ld
	$(ARM_CC) $(ARM_FW_FLAGS) $(ARM_LINK) -T fw/target/lpc1768.ld $(filter %.o,$^) -lm -Wl,-Map=$(BUILD)/fwarm/hs_fw_lpc1768.map -o $@

# The image for the mbed's USB drive: raw binary from address 0, the boot ROM's vector checksum filled in.
$(BUILD)/hs_fw_lpc1768.bin: $(BUILD)/fwarm/hs_fw_lpc1768.elf gen/lpc_checksum.py
	$(ARM_OBJCOPY) -O binary $< $@.tmp
	$(PYTHON) gen/lpc_checksum.py $@.tmp
	mv $@.tmp $@

lpc1768-bin: $(BUILD)/hs_fw_lpc1768.bin
	@$(ARM_SIZE) $(BUILD)/fwarm/hs_fw_lpc1768.elf | awk 'NR == 2 { printf "flash %d B (text+data), RAM %d B (data+bss)\n", $$1 + $$2, $$2 + $$3 }'
	@echo "$(abspath $(BUILD)/hs_fw_lpc1768.bin): copy it onto the mbed's USB drive (MBED), then press its reset button"

# The same core for QEMU's mps2-an385 (an emulated Cortex-M3): fw/target/mps2_*.c
$(BUILD)/fwarm/hs_fw_mps2.elf: $(patsubst %.c,$(BUILD)/fwarm/%.o,$(MPS2_SRC)) fw/target/mps2.ld fw/target/cm3_sections.ld
	$(ARM_CC) $(ARM_FW_FLAGS) $(ARM_LINK) -T fw/target/mps2.ld $(filter %.o,$^) -lm -Wl,-Map=$(BUILD)/fwarm/hs_fw_mps2.map -o $@

qemu-elf: $(BUILD)/fwarm/hs_fw_mps2.elf
	@$(ARM_SIZE) $< | awk 'NR == 2 { printf "flash %d B (text+data), RAM %d B (data+bss)\n", $$1 + $$2, $$2 + $$3 }'

# Runs it with UART0 on a pty (QEMU prints which) and SENSORS=file records, until Ctrl-C.
qemu-run: $(BUILD)/fwarm/hs_fw_mps2.elf
	$(QEMU) -M mps2-an385 -nographic -monitor none -serial pty -kernel $< -chardev stdio,id=semi \
		-semihosting-config enable=on,target=native,chardev=semi,arg=hs_fw_mps2$(if $(SENSORS),$(comma)arg=--sensors$(comma)arg=$(abspath $(SENSORS)))

# the very .bin a user drags onto the mbed, run on the emulated LPC1768 (hilstation/emu/; `pip install
# hilstation[emu]`): its UART0 on a pty the host tools open; SENSORS=feed.bin for what the sensors measure
# the checkout's venv (./tools/test.sh or the README's first command made it) when there is one
EMU_PYTHON ?= $(if $(wildcard ../.venv/bin/python),$(abspath ../.venv/bin/python),$(PYTHON))
lpc1768-emu-run: $(BUILD)/hs_fw_lpc1768.bin $(EMU_MODELS)
	$(EMU_PYTHON) -m hilstation emu $(abspath $<) --models $(abspath $(EMU_MODELS))$(if $(SENSORS), --sensors $(abspath $(SENSORS)))

fw-arm-size: $(BUILD)/fwarm/hs_fw_lpc1768.elf
	$(ARM_SIZE) $<
	@$(ARM_SIZE) $< | awk 'NR == 2 { printf "fw core for Cortex-M3: flash %d B (text+data), RAM %d B (data+bss)\n", $$1 + $$2, $$2 + $$3 }'
	@# deepest single frames (bytes, function); a request's chain is hs_fw_rx -> hs_request -> hs_send ->
	@# hs_frame_encode -> hs_cobs_encode
	@find $(BUILD)/fwarm -name '*.su' | xargs cat | awk -F'\t' '{ print "stack:", $$2, "bytes", $$1 }' | sort -k2 -n -r | head -5

# -- sensor drivers (fw/drivers/) -----------------------------------------------------------------------

$(BUILD)/test_drivers: tests/test_drivers.c fw/models/sensor_models.c fw/models/sensor_models.h $(DRIVER_SRC) $(DRIVER_HDR) | $(BUILD)
	$(CC) $(WARN) $(SAN) -Ifw/drivers -Ifw/models tests/test_drivers.c fw/models/sensor_models.c $(DRIVER_SRC) -o $@

drivers-test: $(BUILD)/test_drivers
	$(BUILD)/test_drivers

# the same register models as a shared library: the LPC1768 emulator's I2C slaves (hilstation/emu/)
EMU_MODELS := $(BUILD)/libhs_sensor_models.so
$(EMU_MODELS): fw/models/sensor_bus_lib.c fw/models/sensor_models.c fw/models/sensor_models.h $(DRIVER_HDR) | $(BUILD)
	$(CC) $(WARN) -O2 -fPIC -shared -Ifw/drivers -Ifw/models fw/models/sensor_bus_lib.c fw/models/sensor_models.c -o $@

emu-models: $(EMU_MODELS)

# the drivers as the LPC1768 build compiles them (-Werror, Cortex-M3): code size and deepest frame
drivers-arm-size: $(patsubst %.c,$(BUILD)/fwarm/%.o,$(DRIVER_SRC))
	$(ARM_SIZE) -t $^
	@find $(BUILD)/fwarm/fw/drivers -name '*.su' | xargs cat | awk -F'\t' '{ print "stack:", $$2, "bytes", $$1 }' | sort -k2 -n -r | head -3

clean:
	rm -rf $(BUILD)
