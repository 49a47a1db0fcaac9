"""Build tiny, randomly initialised LLaVA and DETR checkpoints from configs (no download).

They have the real architectures (LlavaForConditionalGeneration, DetrForObjectDetection with a
ResNet backbone) and load through the same from_pretrained calls as the real checkpoints, so the
backends, the HTTP service and the benchmarks are exercised end to end on a CPU.

The tokenizer is a word-level `tokenizers.Tokenizer` whose vocabulary holds every action name and
the separator ", " as single tokens (vLLM's structured outputs need a token for ", "; see
shared/notes/vllm-cpu.md), plus the words of the prompt template.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from services.common.categories import OBJECT_TYPES
from services.inference.prompting import ACTION_NAMES, SEPARATOR

LLAVA_DIR: Final = "tiny-llava"
DETR_DIR: Final = "tiny-detr"
IMAGE_TOKEN: Final = "<image>"
SPECIAL_TOKENS: Final = ("<unk>", "<pad>", "<s>", "</s>", IMAGE_TOKEN)
# llava-1.5's conversation format: "USER: <image>\n{text} ASSISTANT:".
CHAT_TEMPLATE: Final = (
    "{% for message in messages %}"
    "{% if message['role'] == 'user' %}USER: {% else %}ASSISTANT: {% endif %}"
    "{% for item in message['content'] %}"
    "{% if item['type'] == 'image' %}<image>\n{% else %}{{ item['text'] }}{% endif %}"
    "{% endfor %}"
    "{% if message['role'] != 'user' %}</s>{% endif %} "
    "{% endfor %}"
    "{% if add_generation_prompt %}ASSISTANT:{% endif %}"
)
_PIECE: Final = r", |\w+|[^\w\s]"
_EXTRA_WORDS: Final = (
    "USER ASSISTANT navigate pick up to the Agent at facing camera deg holding nothing Believed"
    " objects none seen yet conf Recent actions Answer Goal Now Example"
    " 0 1 2 3 4 5 6 7 8 9 00 10 25 50 75 90 180 270 . , : ; ( ) - ' \n"
)


@dataclass(frozen=True, slots=True)
class TinyModelPaths:
    llava: Path
    detr: Path


def _vocabulary() -> list[str]:
    from services.common.schemas.inference import ProposeRequest
    from services.inference.prompting import build_prompt

    sample = ProposeRequest.model_validate(
        {"state": {"position": {"x": 0.0, "z": 0.0}}, "goal": {"object_type": "Apple"}}
    )
    words = set(re.findall(_PIECE, build_prompt(sample).text + " " + _EXTRA_WORDS))
    words.update(OBJECT_TYPES)
    words.difference_update(ACTION_NAMES)
    words.discard(SEPARATOR)
    return [*SPECIAL_TOKENS, *ACTION_NAMES, SEPARATOR, *sorted(words)]


def build_tokenizer() -> object:
    """A PreTrainedTokenizerFast over a word-level vocabulary (returned untyped: lazy import)."""
    from tokenizers import Regex, Tokenizer, decoders, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast

    vocab = {w: i for i, w in enumerate(_vocabulary())}
    tok = Tokenizer(models.WordLevel(vocab, unk_token="<unk>"))
    tok.pre_tokenizer = pre_tokenizers.Split(Regex(_PIECE), behavior="removed", invert=True)
    tok.decoder = decoders.Fuse()  # generated pieces concatenate exactly: "MoveAhead" + ", "
    fast = PreTrainedTokenizerFast(  # type: ignore[no-untyped-call]
        tokenizer_object=tok,
        unk_token="<unk>",
        pad_token="<pad>",
        bos_token="<s>",
        eos_token="</s>",
        extra_special_tokens={"image_token": IMAGE_TOKEN},
    )
    fast.padding_side = "left"
    return fast


def build_llava(out: Path, seed: int = 0) -> Path:
    import torch
    from transformers import (
        CLIPImageProcessorPil,
        LlavaConfig,
        LlavaForConditionalGeneration,
        LlavaProcessor,
    )

    torch.manual_seed(seed)
    tokenizer = build_tokenizer()
    vocab_size = len(tokenizer)  # type: ignore[arg-type]
    image_id = tokenizer.convert_tokens_to_ids(IMAGE_TOKEN)  # type: ignore[attr-defined]
    config = LlavaConfig(
        text_config={
            "model_type": "llama",
            "vocab_size": vocab_size,
            "hidden_size": 128,
            "num_hidden_layers": 2,
            "num_attention_heads": 2,
            "num_key_value_heads": 2,
            "intermediate_size": 256,
            "max_position_embeddings": 1024,
            "pad_token_id": tokenizer.pad_token_id,  # type: ignore[attr-defined]
            "bos_token_id": tokenizer.bos_token_id,  # type: ignore[attr-defined]
            "eos_token_id": tokenizer.eos_token_id,  # type: ignore[attr-defined]
        },
        vision_config={
            "model_type": "clip_vision_model",
            "image_size": 8,
            "patch_size": 2,
            "num_channels": 3,
            "hidden_size": 64,
            "projection_dim": 64,
            "num_hidden_layers": 2,
            "num_attention_heads": 2,
            "intermediate_size": 128,
        },
        image_token_index=image_id,
        vision_feature_layer=-1,
        vision_feature_select_strategy="default",
        image_seq_length=(8 // 2) ** 2,
        projector_hidden_act="gelu",
    )
    model = LlavaForConditionalGeneration(config).eval()  # type: ignore[no-untyped-call]
    model.generation_config.pad_token_id = tokenizer.pad_token_id  # type: ignore[attr-defined]
    model.generation_config.eos_token_id = tokenizer.eos_token_id  # type: ignore[attr-defined]
    image_processor = CLIPImageProcessorPil(
        size={"shortest_edge": 8}, crop_size={"height": 8, "width": 8}
    )
    processor = LlavaProcessor(  # type: ignore[no-untyped-call]
        image_processor=image_processor,
        tokenizer=tokenizer,
        patch_size=2,
        vision_feature_select_strategy="default",
        num_additional_image_tokens=1,
        chat_template=CHAT_TEMPLATE,
    )
    out.mkdir(parents=True, exist_ok=True)
    model.save_pretrained(out)
    processor.save_pretrained(out)
    return out


def build_detr(out: Path, seed: int = 0, image_size: int = 64) -> Path:
    import torch
    from transformers import DetrConfig, DetrForObjectDetection, DetrImageProcessorPil, ResNetConfig

    torch.manual_seed(seed)
    # out_features/out_indices are BackboneConfigMixin keywords, hence the dict.
    backbone_kwargs: dict[str, Any] = {
        "num_channels": 3,
        "embedding_size": 10,
        "hidden_sizes": [10, 20, 30, 40],
        "depths": [1, 1, 2, 1],
        "hidden_act": "relu",
        "out_features": ["stage2", "stage3", "stage4"],
        "out_indices": [2, 3, 4],
    }
    backbone = ResNetConfig(**backbone_kwargs)
    id2label = dict(enumerate(OBJECT_TYPES))
    detr_kwargs: dict[str, Any] = {
        "backbone_config": backbone,
        "d_model": 32,
        "encoder_layers": 2,
        "decoder_layers": 2,
        "encoder_attention_heads": 4,
        "decoder_attention_heads": 4,
        "encoder_ffn_dim": 64,
        "decoder_ffn_dim": 64,
        "num_queries": 12,
        "num_labels": len(OBJECT_TYPES),
        "id2label": id2label,
        "label2id": {v: k for k, v in id2label.items()},
    }
    config = DetrConfig(**detr_kwargs)
    model = DetrForObjectDetection(config).eval()  # type: ignore[no-untyped-call]
    processor = DetrImageProcessorPil(
        size={"shortest_edge": image_size, "longest_edge": image_size}
    )
    out.mkdir(parents=True, exist_ok=True)
    model.save_pretrained(out)
    processor.save_pretrained(out)
    return out


def build_tiny_models(out: Path, seed: int = 0) -> TinyModelPaths:
    """Write `out/tiny-llava` and `out/tiny-detr`; both load with from_pretrained offline."""
    return TinyModelPaths(
        llava=build_llava(out / LLAVA_DIR, seed), detr=build_detr(out / DETR_DIR, seed)
    )


def export_for_vllm(src: Path, dst: Path) -> Path:
    """A copy of a tiny LLaVA whose vision weights use the key layout vLLM's loader expects.

    transformers 5.x saves the CLIP tower as `vision_tower.embeddings...`; vLLM 0.32 looks for
    `vision_tower.vision_model.embeddings...` (shared/notes/vllm-cpu.md).
    """
    import shutil

    from safetensors.torch import load_file, save_file

    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    weights = load_file(str(src / "model.safetensors"))
    renamed = {
        (
            "vision_tower.vision_model." + k[len("vision_tower.") :]
            if k.startswith("vision_tower.") and not k.startswith("vision_tower.vision_model.")
            else k
        ): v
        for k, v in weights.items()
    }
    save_file(renamed, str(dst / "model.safetensors"), metadata={"format": "pt"})
    return dst
