# hilstation protocol, C side.
#
#   make test         host build with -fsanitize=address,undefined: shared vectors + fuzz + filter chain
#   make arm-size     Cortex-M3 build (arm-none-eabi-gcc -mcpu=cortex-m3 -mthumb -Os), prints code size
#   make fw-host      the firmware core (fw/) as a device on a pty: $(BUILD)/hs_fw_host
#   make fw-test      firmware core unit tests (tests/test_fw.c) under ASan/UBSan
#   make fw-arm-size  the firmware core + codec + filter linked for the LPC1768 (Cortex-M3): flash/RAM/stack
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

CODEC_SRC := c/hs_bytes.c c/hs_cobs.c c/hs_crc32.c c/hs_frame.c c/hs_messages.c c/hs_params.c c/hs_schema.c
FILTER_SRC := c/hs_filter.c
CODEC_HDR := $(wildcard c/*.h)
WARN := -std=c99 -Wall -Wextra -Werror -Wpedantic -Wshadow -Wconversion -Wstrict-prototypes
SAN := -g -O1 -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer

CC ?= gcc
ARM_CC ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
ARM_FLAGS := -mcpu=cortex-m3 -mthumb -Os -ffunction-sections -fdata-sections -fstack-usage

.PHONY: test vectors fuzz filter arm-size fw-host fw-test fw-arm-size drivers-test drivers-arm-size clean FORCE

test: vectors fuzz filter fw-test drivers-test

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

fuzz: $(BUILD)/fuzz_decoder
	$(BUILD)/fuzz_decoder $(FUZZ_SEED) $(FUZZ_BYTES)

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
FW_CFLAGS := $(WARN) -ffp-contract=off -Ic -Ifw -Ifw/drivers
ARM_FW_FLAGS := -mcpu=cortex-m3 -mthumb -Os -ffunction-sections -fdata-sections -fstack-usage
ARM_LINK := -nostartfiles --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections -T fw/target/lpc1768.ld
FW_ARM_SRC := $(CODEC_SRC) $(FILTER_SRC) $(FW_SRC) fw/target/lpc1768_hal.c fw/target/lpc1768_main.c \
	fw/target/lpc1768_i2c.c fw/drivers/hs_i2c.c fw/drivers/hs_itg3200.c fw/drivers/hs_adxl345.c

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

$(BUILD)/fwarm/%.o: %.c $(CODEC_HDR) $(FW_HDR) $(wildcard fw/drivers/*.h fw/target/*.h) $(BUILD)/fw-config.stamp
	mkdir -p $(dir $@)
	$(ARM_CC) $(FW_CFLAGS) $(FW_DEFS) $(ARM_FW_FLAGS) -c $< -o $@

$(BUILD)/fwarm/hs_fw_lpc1768.elf: $(patsubst %.c,$(BUILD)/fwarm/%.o,$(FW_ARM_SRC)) fw/target/lpc1768.ld
	$(ARM_CC) $(ARM_FW_FLAGS) $(ARM_LINK) $(filter %.o,$^) -lm -Wl,-Map=$(BUILD)/fwarm/hs_fw_lpc1768.map -o $@

fw-arm-size: $(BUILD)/fwarm/hs_fw_lpc1768.elf
	$(ARM_SIZE) $<
	@$(ARM_SIZE) $< | awk 'NR == 2 { printf "fw core for Cortex-M3: flash %d B (text+data), RAM %d B (data+bss)\n", $$1 + $$2, $$2 + $$3 }'
	@# deepest single frames (bytes, function); a request's chain is hs_fw_rx -> hs_request -> hs_send ->
	@# hs_frame_encode -> hs_cobs_encode
	@find $(BUILD)/fwarm -name '*.su' | xargs cat | awk -F'\t' '{ print "stack:", $$2, "bytes", $$1 }' | sort -k2 -n -r | head -5

# -- sensor drivers (fw/drivers/) -----------------------------------------------------------------------

DRIVER_SRC := fw/drivers/hs_i2c.c fw/drivers/hs_itg3200.c fw/drivers/hs_adxl345.c
DRIVER_HDR := $(wildcard fw/drivers/*.h)

$(BUILD)/test_drivers: tests/test_drivers.c tests/sensor_models.c tests/sensor_models.h $(DRIVER_SRC) $(DRIVER_HDR) | $(BUILD)
	$(CC) $(WARN) $(SAN) -Ifw/drivers -Itests tests/test_drivers.c tests/sensor_models.c $(DRIVER_SRC) -o $@

drivers-test: $(BUILD)/test_drivers
	$(BUILD)/test_drivers

# the drivers as the LPC1768 build compiles them (-Werror, Cortex-M3): code size and deepest frame
drivers-arm-size: $(patsubst %.c,$(BUILD)/fwarm/%.o,$(DRIVER_SRC))
	$(ARM_SIZE) -t $^
	@find $(BUILD)/fwarm/fw/drivers -name '*.su' | xargs cat | awk -F'\t' '{ print "stack:", $$2, "bytes", $$1 }' | sort -k2 -n -r | head -3

clean:
	rm -rf $(BUILD)
