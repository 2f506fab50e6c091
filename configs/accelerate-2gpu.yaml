# accelerate launch --config_file configs/accelerate-2gpu.yaml -m gsr_sym.train.cli sft --config configs/gpu-sft-qwen3-8b.toml
# Two GPUs, data parallel (DDP), bfloat16: with batch_size 4 and grad_accum 16 the global batch is 128.
compute_environment: LOCAL_MACHINE
distributed_type: MULTI_GPU
num_machines: 1
num_processes: 2
machine_rank: 0
gpu_ids: all
mixed_precision: bf16
main_training_function: main
rdzv_backend: static
same_network: true
use_cpu: false
downcast_bf16: 'no'
