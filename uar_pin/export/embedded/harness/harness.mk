# Build the trace-replay harness (and the footprint program) against a library written by uar_pin.export.embedded.
#
# DIR: this file's folder -- package data (uar_pin.export.embedded.HARNESS_DIR), or a copy made by
# uar_pin.export.embedded.copy_harness(DIR); it finds harness.c, startup.c, mps2.ld, minimal.c next to itself.
#
#   make -f DIR/harness.mk LIB=build/emb TRACE=build/trace OUT=build/h [TARGET=host|cortex-m7|cortex-m4f]
#        [SANITIZE=1]   host only: -fsanitize=address,undefined, every report fatal
#
# host:   OUT/harness             run: OUT/harness replay | faults | bench N
# target: OUT/harness.elf, OUT/minimal.elf, and OUT/lib/libuar_ctrl.a; run under QEMU with semihosting:
#   qemu-system-arm -M mps2-an500 (Cortex-M7) | -M mps2-an386 (Cortex-M4F) -nographic \
#       -semihosting-config enable=on,target=native,arg=harness,arg=replay -kernel OUT/harness.elf
HERE := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
TARGET ?= host
CROSS ?= arm-none-eabi-
ifndef LIB
  $(error LIB=dir of the generated library is required)
endif
ifndef TRACE
  $(error TRACE=dir of uar_trace.h / uar_trace.c is required)
endif
OUT ?= $(LIB)/harness-$(TARGET)
OUT := $(abspath $(OUT))
WARN := -std=c99 -pedantic -Wall -Wextra -Werror
ifeq ($(TARGET),host)
  HOSTCC ?= cc
  ifeq ($(SANITIZE),1)
    SAN := -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
    LIBFLAGS := OPT=-O1 EXTRA_CFLAGS="-g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all"
  else
    SAN := -O2
    LIBFLAGS :=
  endif
  all: $(OUT)/harness
else
  ifeq ($(TARGET),cortex-m7)
    ARCH ?= -mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb
  else ifeq ($(TARGET),cortex-m4f)
    ARCH ?= -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb
  else
    $(error TARGET=$(TARGET): expected host, cortex-m7 or cortex-m4f)
  endif
  TCC := $(CROSS)gcc
  TFLAGS := $(WARN) $(ARCH) -O2 -ffp-contract=off -ffunction-sections -fdata-sections
  LDFLAGS := -T $(HERE)/mps2.ld -nostartfiles -Wl,--gc-sections
  all: $(OUT)/harness.elf $(OUT)/minimal.elf
endif
.PHONY: all lib
LIBA := $(OUT)/lib/libuar_ctrl.a

lib:
	$(MAKE) -s -C $(LIB) TARGET=$(TARGET) BUILD=$(OUT)/lib $(LIBFLAGS) lib

$(LIBA): lib

$(OUT)/harness: $(HERE)/harness.c $(TRACE)/uar_trace.c $(LIBA)
	$(HOSTCC) $(WARN) $(SAN) -I$(LIB) -I$(TRACE) $(HERE)/harness.c $(TRACE)/uar_trace.c $(LIBA) -lm -o $@

$(OUT)/harness.elf: $(HERE)/harness.c $(HERE)/startup.c $(TRACE)/uar_trace.c $(LIBA)
	$(TCC) $(TFLAGS) -I$(LIB) -I$(TRACE) $(HERE)/startup.c $(HERE)/harness.c $(TRACE)/uar_trace.c $(LIBA) \
	    $(LDFLAGS) --specs=rdimon.specs -Wl,-Map=$(OUT)/harness.map -lm -o $@

$(OUT)/minimal.elf: $(HERE)/minimal.c $(HERE)/startup.c $(LIBA)
	$(TCC) $(TFLAGS) -DUAR_NO_STDIO -I$(LIB) $(HERE)/startup.c $(HERE)/minimal.c $(LIBA) \
	    $(LDFLAGS) --specs=nano.specs -Wl,-Map=$(OUT)/minimal.map -lm -lc -lnosys -o $@
