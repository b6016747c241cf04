# Cortex-M7 (ARMv7E-M, double-precision FPU fpv5-d16, hard-float ABI);
# images run under QEMU's MPS2 AN500 (Cortex-M7).
set(BIPOSE_CPU_FLAGS "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard")
set(BIPOSE_QEMU_MACHINE mps2-an500)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi-common.cmake)
