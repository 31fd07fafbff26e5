# Node firmware for the mperl bus.
#
#   make test                 host build (gcc, -Werror), unit tests, node simulator, and the
#                             AVR PING test under simavr when avr-gcc and libsimavr are there
#   make host                 build/test_firmware and build/node_host (the test robot's nodes)
#   make sim ROBOT_HEADER=h   build/sim/<h>/node_host: a simulator of the nodes in header h
#   make avr ROBOT_HEADER=h NODE=a   build/avr/<h>/node_<a>.hex for the ATmega328P
#
# ROBOT_HEADER is a <module>_nodes.h written by mperlc (absolute, or relative to this
# directory or to the directory make was started from); NODE is the node's bus address.

CC ?= gcc
AVR_CC ?= avr-gcc
AVR_OBJCOPY ?= avr-objcopy
AVR_SIZE ?= avr-size
BUILD ?= build
NODE ?= 1
ROBOT_HEADER ?= test/test_robot_nodes.h

WARN := -std=c99 -Wall -Wextra -Werror -pedantic
CFLAGS_HOST := $(WARN) -O2 -g -Isrc
# The unit tests run under AddressSanitizer and UndefinedBehaviorSanitizer: any finding
# (an overflow, a bad memcpy, an out-of-bounds access) fails `make test`.
SANITIZE := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
CFLAGS_AVR := $(WARN) -Os -mmcu=atmega328p -DF_CPU=16000000UL -Isrc \
              -ffunction-sections -fdata-sections -Wl,--gc-sections

# Resolve the header wherever it was given from (make -C changes directory).
HEADER := $(if $(filter /%,$(ROBOT_HEADER)),$(ROBOT_HEADER),$(if $(wildcard $(ROBOT_HEADER)),$(abspath $(ROBOT_HEADER)),$(abspath $(PWD)/$(ROBOT_HEADER))))
HEADER_NAME := $(basename $(notdir $(HEADER)))
TEST_HEADER := $(abspath test/test_robot_nodes.h)

CORE := src/protocol.c src/stepper.c src/node.c
HEADERS := $(wildcard src/*.h)
VECTORS := ../tests/vectors/protocol_vectors.json

.PHONY: all test host sim avr simavr-test fuzz clean

all: test

host: $(BUILD)/test_firmware $(BUILD)/node_host

test: host
	$(BUILD)/test_firmware $(VECTORS)
	@$(MAKE) --no-print-directory simavr-test

$(BUILD)/test_firmware: $(CORE) src/hal_host.c test/test_main.c test/json.c test/json.h $(HEADERS) $(TEST_HEADER)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) $(SANITIZE) -Itest -o $@ $(CORE) src/hal_host.c test/test_main.c test/json.c -lm

$(BUILD)/node_host: $(CORE) src/hal_host.c src/main_host.c $(HEADERS) $(TEST_HEADER)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -DROBOT_HEADER_STR='"$(TEST_HEADER)"' -o $@ $(CORE) src/hal_host.c src/main_host.c

# libFuzzer on the frame parser and node_handle (test/fuzz_node.c), with ASan and UBSan:
#   make fuzz [FUZZ_SECONDS=25]   needs clang (Debian: clang, libclang-rt-14-dev)
FUZZ_CC ?= clang
FUZZ_SECONDS ?= 25
FUZZ_CORPUS := $(BUILD)/fuzz_corpus

$(BUILD)/fuzz_node: $(CORE) src/hal_host.c test/fuzz_node.c $(HEADERS) $(TEST_HEADER)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) -std=c99 -g -O1 -Isrc -Itest -fsanitize=fuzzer,address,undefined \
	    -fno-sanitize-recover=all -o $@ $(CORE) src/hal_host.c test/fuzz_node.c

fuzz: $(BUILD)/fuzz_node
	@mkdir -p $(FUZZ_CORPUS)
	$(BUILD)/fuzz_node -max_total_time=$(FUZZ_SECONDS) -max_len=512 -print_final_stats=1 \
	    -error_exitcode=1 $(FUZZ_CORPUS)

sim: $(BUILD)/sim/$(HEADER_NAME)/node_host

$(BUILD)/sim/$(HEADER_NAME)/node_host: $(CORE) src/hal_host.c src/main_host.c $(HEADERS) $(HEADER)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -DROBOT_HEADER_STR='"$(HEADER)"' -o $@ $(CORE) src/hal_host.c src/main_host.c

AVR_OUT := $(BUILD)/avr/$(HEADER_NAME)/node_$(NODE)

avr: $(AVR_OUT).hex

$(AVR_OUT).elf: $(CORE) src/hal_avr.c src/main_avr.c $(HEADERS) $(HEADER)
	@mkdir -p $(dir $@)
	$(AVR_CC) $(CFLAGS_AVR) -DNODE_ADDRESS=$(NODE) -DROBOT_HEADER_STR='"$(HEADER)"' -o $@ $(CORE) src/hal_avr.c src/main_avr.c
	$(AVR_SIZE) $@

$(AVR_OUT).hex: $(AVR_OUT).elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@

# The AVR build of test node 2 must answer a PING on simavr's UART.
SIMAVR_OK := $(and $(shell command -v $(AVR_CC)),$(wildcard /usr/include/simavr/sim_avr.h))

simavr-test:
ifeq ($(SIMAVR_OK),)
	@echo "SKIP simavr-test: needs avr-gcc, avr-libc and libsimavr-dev"
else
	@$(MAKE) --no-print-directory avr ROBOT_HEADER=$(TEST_HEADER) NODE=2
	$(CC) -std=c99 -Wall -Wextra -O1 -I/usr/include/simavr -o $(BUILD)/simavr_ping test/simavr_ping.c -lsimavr
	$(BUILD)/simavr_ping $(BUILD)/avr/test_robot_nodes/node_2.elf 2
endif

clean:
	rm -rf $(BUILD)
